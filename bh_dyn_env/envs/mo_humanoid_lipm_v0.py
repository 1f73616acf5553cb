"""mo-humanoid-lipm-v0: Gymnasium's humanoid with a vector reward of forward progress, robustness, efficiency."""

from __future__ import annotations

import numpy as np
from gymnasium.spaces import Box
from gymnasium.utils import EzPickle

from bh_dyn_env._checks import record_arguments
from bh_dyn_env.envs.humanoid_lipm_v0 import HumanoidLIPMEnv
from bh_dyn_env.rewards import objective_vector


class MOHumanoidLIPMEnv(HumanoidLIPMEnv, EzPickle):
    """
    ## Description
    Multi-objective version of `humanoid-lipm-v0`: the same humanoid, reference, observations,
    actions, starting state and episode end (see that environment's card); only the reward
    differs.

    ## Reward Space
    The reward is 3-dimensional, `Box(-inf, inf, (3,), float32)`, built from the terms that
    `humanoid-lipm-v0` reports in `info`, exactly as `mo-bh-dyn-v0` builds its own:
    - 0: forward progress, `reward_forward`
    - 1: robustness (tracking the humanoid's LIPM reference), `reward_robustness`
    - 2: energy efficiency, `reward_efficiency`

    A third of the survive reward and control cost, $(R_h + R_c) / 3$, is added to each
    objective, so `humanoid-lipm-v0`'s scalar reward is the linear scalarization with unit
    weights, up to the float32 rounding of the vector reward:

    ```python
    import mo_gymnasium as mo_gym
    import numpy as np
    from mo_gymnasium.wrappers import LinearReward

    import bh_dyn_env  # noqa: F401

    env = mo_gym.make("mo-humanoid-lipm-v0")
    env = LinearReward(env, weight=np.array([1.0, 1.0, 1.0]))
    ```

    MO-Gymnasium's `mo-humanoid-v5` has other objectives (forward velocity and control cost)
    and no reference.

    ## Arguments
    All arguments of `humanoid-lipm-v0`.

    ## Version History
    * v0: Initial release.
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        record_arguments(self, **kwargs)
        self.reward_dim = 3
        self.reward_space = Box(low=-np.inf, high=np.inf, shape=(self.reward_dim,), dtype=np.float32)

    def step(self, action):
        observation, _, terminated, truncated, info = super().step(action)
        return observation, objective_vector(info), terminated, truncated, info
