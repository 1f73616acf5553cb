"""Rebuild the shipped reference cache: ``python -m bh_dyn_env.reference --rebuild-cache``.

The cache holds the reference of every registered environment at its default arguments, so
that ``make`` loads it instead of solving the IK. A stale file is never used: each file is
named by the fingerprint of the model, spec, gait and sampling period it was made for.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym

import bh_dyn_env
from bh_dyn_env.reference.trajectory import CACHE_DIR, generate_reference


def rebuild_cache() -> list[str]:
    """Regenerate the cache files of all registered environments; returns their names.

    Each file is replaced whole, and stale files go only once every new one is written, so an
    interrupted rebuild leaves a cache that loads.
    """
    CACHE_DIR.mkdir(exist_ok=True)
    written = []
    for env_id in bh_dyn_env.ENV_IDS:
        env = gym.make(env_id, disable_env_checker=True).unwrapped
        start = time.perf_counter()
        reference = generate_reference(env.model, env.biped_spec, env.gait, env.dt, use_cache=False)
        name = f"{reference.key}.npz"
        if name not in written:  # twin ids share their reference
            reference.save(CACHE_DIR / name)
            written.append(name)
        print(f"{env_id}: {name} ({len(reference)} samples, {time.perf_counter() - start:.3f} s)")
        env.close()
    for stale in CACHE_DIR.glob("*.npz"):
        if stale.name not in written:
            stale.unlink()
    return written


def main() -> None:
    parser = argparse.ArgumentParser(
        prog="python -m bh_dyn_env.reference", description="Rebuild the shipped reference cache."
    )
    parser.add_argument("--rebuild-cache", action="store_true", help="regenerate the shipped cache files")
    args = parser.parse_args()
    if not args.rebuild_cache:
        parser.print_help()
        return
    rebuild_cache()


if __name__ == "__main__":
    main()
