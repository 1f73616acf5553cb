"""bh-dyn-env: the BH biped with a LIPM reference gait for Gymnasium and MO-Gymnasium.

Importing the package registers its environments::

    import gymnasium as gym
    import bh_dyn_env  # noqa: F401

    env = gym.make("bh-dyn-v0")
"""

from bh_dyn_env.registration import ENV_IDS, register_envs

__version__ = "0.1.0"
__all__ = ["ENV_IDS", "__version__"]

register_envs()
