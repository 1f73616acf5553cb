"""Registers the package's environments with Gymnasium (and so with MO-Gymnasium)."""

from gymnasium.envs.registration import register, registry

# Every id this package registers; tests run over this list. The humanoid ids name the
# robot, as Gymnasium's Humanoid does, and the LIPM prior that sets them apart from it.
ENV_IDS = ("bh-dyn-v0", "mo-bh-dyn-v0", "humanoid-lipm-v0", "mo-humanoid-lipm-v0")


def register_envs() -> None:
    """Register every environment once; importing ``bh_dyn_env`` calls this."""
    if "bh-dyn-v0" in registry:
        return
    register(
        id="bh-dyn-v0",
        entry_point="bh_dyn_env.envs.bh_dyn_v0:BHDynEnv",
        max_episode_steps=3000,
    )
    register(
        id="mo-bh-dyn-v0",
        entry_point="bh_dyn_env.envs.mo_bh_dyn_v0:MOBHDynEnv",
        max_episode_steps=3000,
    )
    # Humanoid-v5's limit: 1000 steps of 0.015 s.
    register(
        id="humanoid-lipm-v0",
        entry_point="bh_dyn_env.envs.humanoid_lipm_v0:HumanoidLIPMEnv",
        max_episode_steps=1000,
    )
    register(
        id="mo-humanoid-lipm-v0",
        entry_point="bh_dyn_env.envs.mo_humanoid_lipm_v0:MOHumanoidLIPMEnv",
        max_episode_steps=1000,
    )
