"""Registers the package's environments with Gymnasium (and so with MO-Gymnasium)."""

from gymnasium.envs.registration import register, registry

# Every id this package registers; tests run over this list.
ENV_IDS = ("bh-dyn-v0", "mo-bh-dyn-v0")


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
