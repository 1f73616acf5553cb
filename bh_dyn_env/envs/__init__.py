"""The environments of bh-dyn-env, one module per environment and version."""

from bh_dyn_env.envs.bh_dyn_v0 import BHDynEnv
from bh_dyn_env.envs.humanoid_lipm_v0 import HumanoidLIPMEnv
from bh_dyn_env.envs.mo_bh_dyn_v0 import MOBHDynEnv
from bh_dyn_env.envs.mo_humanoid_lipm_v0 import MOHumanoidLIPMEnv

__all__ = ["BHDynEnv", "HumanoidLIPMEnv", "MOBHDynEnv", "MOHumanoidLIPMEnv"]
