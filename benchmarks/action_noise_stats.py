"""Measured standard deviation of ActionNoise, read from the controls the simulator applies.

Steps each environment with the zero action (the middle of every action range here) through
``ActionNoise`` and prints, per sigma, the range and mean over action dimensions of the measured
standard deviation of ``data.ctrl`` divided by the requested ``sigma x half-range``: 1.0 is
exact, and clipping to the action space pulls it below 1 as sigma grows.

    python benchmarks/action_noise_stats.py
    python benchmarks/action_noise_stats.py --steps 1000 --sigmas 0.2
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import tyro

import bh_dyn_env  # noqa: F401  (registers the package's ids)
from bh_dyn_env.wrappers import ActionNoise


@dataclass
class Args:
    """What to measure."""

    env_ids: tuple[str, ...] = ("Humanoid-v5", "bh-dyn-v0")
    """Environments; their action ranges must be centred on zero."""
    sigmas: tuple[float, ...] = (0.1, 0.3)
    """Noise levels, as fractions of each dimension's half-range."""
    steps: int = 10_000
    """Noisy steps (draws) per environment and sigma."""
    seed: int = 0
    """Seed of the first reset."""

    def __post_init__(self) -> None:
        # A ratio to sigma needs sigma > 0, and a standard deviation two draws or more.
        if not self.sigmas or not all(math.isfinite(s) and s > 0 for s in self.sigmas):
            raise ValueError(f"sigmas must be one or more positive numbers, got {self.sigmas}")
        if self.steps < 2:
            raise ValueError(f"steps must be at least 2, got {self.steps}")
        if self.seed < 0:
            raise ValueError(f"seed must be non-negative, got {self.seed}")
        if not self.env_ids:
            raise ValueError("env_ids must name one or more environments")
        for env_id in self.env_ids:  # all of them before the first is measured; gym.make imports a "module:id"
            try:
                gym.make(env_id, disable_env_checker=True).close()
            except (gym.error.Error, ImportError) as error:
                raise ValueError(f"env_ids: {env_id!r} is not a registered environment ({error})") from error


def applied_controls(env_id: str, sigma: float, steps: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The controls applied over ``steps`` zero-action steps, and each dimension's half-range."""
    env = ActionNoise(gym.make(env_id, disable_env_checker=True), sigma=sigma)
    low, high = env.action_space.low.astype(np.float64), env.action_space.high.astype(np.float64)
    if not np.allclose(low, -high):
        raise ValueError(f"{env_id}'s action ranges are not centred on zero")
    zero = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    ctrl = env.unwrapped.data.ctrl
    env.reset(seed=seed)
    applied = np.empty((steps, *zero.shape))
    for k in range(steps):
        _, _, terminated, truncated, _ = env.step(zero)
        applied[k] = ctrl
        if terminated or truncated:
            env.reset()
    env.close()
    return applied, high


def main(args: Args) -> dict:
    results = {}
    print("measured std of the applied control / (sigma x half-range), over action dimensions:")
    for env_id in args.env_ids:
        for sigma in args.sigmas:
            applied, half_range = applied_controls(env_id, sigma, args.steps, args.seed)
            ratio = applied.std(axis=0) / (sigma * half_range)
            results[(env_id, sigma)] = ratio
            spread = f"{ratio.min():.4f} to {ratio.max():.4f}, mean {ratio.mean():.4f}"
            print(f"{env_id:12s} sigma {sigma:.2f}, {args.steps} draws, {ratio.size} dims: {spread}")
    return results


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
