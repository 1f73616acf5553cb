"""Smoke check of bh-dyn-env as `pip install bh-dyn-env` leaves it: the wheel alone, no extras.

Run from outside the repository by .ci/run, with the interpreter of an empty venv the wheel
was installed into. Every registered environment is made through Gymnasium and MO-Gymnasium,
checked by Gymnasium's checker, stepped and rendered off-screen.
"""

from pathlib import Path

import gymnasium as gym
import mo_gymnasium as mo_gym
import numpy as np
from gymnasium.utils.env_checker import check_env
from mo_gymnasium.wrappers import LinearReward

import bh_dyn_env

repository = Path(__file__).resolve().parents[1]
installed = Path(bh_dyn_env.__file__).resolve()
assert repository not in installed.parents, f"bh_dyn_env was imported from the checkout: {installed}"

env_ids = [env_id for env_id, spec in gym.registry.items() if str(spec.entry_point).startswith("bh_dyn_env")]
assert env_ids, "bh_dyn_env registered no environments"
for env_id in env_ids:
    env = mo_gym.make(env_id, render_mode="rgb_array")
    # Gymnasium's checker wants a scalar reward: MO envs go through it scalarised, as in the tests.
    check_env(LinearReward(env) if hasattr(env.unwrapped, "reward_space") else env.unwrapped, skip_render_check=True)
    env.reset(seed=0)
    observation, reward, *_ = env.step(env.action_space.sample())
    assert env.observation_space.contains(observation), f"{env_id}: observation outside its space"
    frame = env.render()
    assert frame.ndim == 3 and frame.std() > 0, f"{env_id}: blank frame"
    env.close()
    print(f"{env_id}: made, checked, stepped and rendered; reward {np.round(reward, 3)}")
print(f"bh-dyn-env {bh_dyn_env.__version__} from {installed.parent}: {len(env_ids)} environments work")
