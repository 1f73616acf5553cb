"""mo-bh-dyn-v0: the BH biped with a vector reward of forward progress, robustness, efficiency."""

from __future__ import annotations

import numpy as np
from gymnasium.spaces import Box
from gymnasium.utils import EzPickle

from bh_dyn_env._checks import record_arguments
from bh_dyn_env.envs.bh_dyn_v0 import BHDynEnv
from bh_dyn_env.rewards import objective_vector


class MOBHDynEnv(BHDynEnv, EzPickle):
    """
    ## Description
    Multi-objective version of `bh-dyn-v0`: the same robot, reference, observations, actions,
    starting state and episode end (see that environment's card); only the reward differs.

    ## Reward Space
    The reward is 3-dimensional, `Box(-inf, inf, (3,), float32)`, built from the terms that
    `bh-dyn-v0` reports in `info`:
    - 0: forward progress, `reward_forward`
    - 1: robustness (tracking the LIPM reference), `reward_robustness`
    - 2: energy efficiency, `reward_efficiency`

    The survive reward and the control cost belong to no single objective; a third of their
    sum, $(R_h + R_c) / 3$, is added to each objective, so every objective pays for a fall.
    `bh-dyn-v0`'s scalar reward is therefore the linear scalarization with unit weights, up to
    the float32 rounding of the vector reward:

    ```python
    import mo_gymnasium as mo_gym
    import numpy as np
    from mo_gymnasium.wrappers import LinearReward

    import bh_dyn_env  # noqa: F401

    env = mo_gym.make("mo-bh-dyn-v0")
    env = LinearReward(env, weight=np.array([1.0, 1.0, 1.0]))
    ```

    and weights on the simplex scale the three objectives while always counting a third of
    survival and control. With `use_reference=False` the robustness objective is only that
    shared third.

    ## Arguments
    All arguments of `bh-dyn-v0`.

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
