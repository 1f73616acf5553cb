"""The environments of bh-dyn-env, one module per environment and version."""

from bh_dyn_env.envs.bh_dyn_v0 import BHDynEnv
from bh_dyn_env.envs.mo_bh_dyn_v0 import MOBHDynEnv

__all__ = ["BHDynEnv", "MOBHDynEnv"]
