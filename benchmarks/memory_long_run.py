"""Memory of one environment over a long random-policy run: RSS and Python allocations.

python benchmarks/memory_long_run.py                  # 1M steps (a few minutes on 2 cores)
python benchmarks/memory_long_run.py --steps 20000    # a quick check
"""

from __future__ import annotations

import json
import resource
import time
import tracemalloc
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import tyro
from peak_memory import peak_rss_mb  # a module beside this script

import bh_dyn_env  # noqa: F401  (registers the environments)


@dataclass
class Args:
    """Sizes of the run."""

    env_id: str = "bh-dyn-v0"
    """Environment to run."""
    steps: int = 1_000_000
    """Environment steps, with resets when an episode ends."""
    samples: int = 20
    """Number of memory readings, evenly spaced over the run."""
    warmup: int = 5_000
    """Steps before the first reading (imports, caches and first table extension)."""
    json_out: Path | None = None
    """Also write the readings to this JSON file."""

    def __post_init__(self) -> None:
        # Growth compares two readings or more, each after at least one step past the warm-up.
        if self.samples < 2:
            raise ValueError(f"samples must be at least 2, got {self.samples}")
        if self.warmup < 0:
            raise ValueError(f"warmup must be non-negative, got {self.warmup}")
        if self.steps < self.warmup + self.samples:
            raise ValueError(f"steps must be at least warmup + samples, {self.warmup + self.samples}, got {self.steps}")
        if self.json_out is not None and not self.json_out.parent.is_dir():
            raise ValueError(f"json_out: no folder {str(self.json_out.parent)!r} to write {self.json_out.name} into")
        if self.json_out is not None and self.json_out.is_dir():  # found only at the end, after the work
            raise ValueError(f"json_out: {str(self.json_out)!r} is a folder; name the file to write")


def rss_mb() -> float:
    """Current resident set size (MB), from /proc."""
    with open("/proc/self/statm") as statm:
        pages = int(statm.read().split()[1])
    return pages * resource.getpagesize() / 2**20


def measured_env(env_id: str) -> gym.Env:
    """The one env the run measures, or a SystemExit naming ``env_id``: no probe env is made to check it first,
    as its memory would stay in the process and count in the readings (about 5 MB)."""
    try:  # gym.make, which imports the module of a "module:id"
        env = gym.make(env_id)
    except (gym.error.Error, ImportError) as error:
        raise SystemExit(f"env_id: {env_id!r} is not a registered environment ({error})") from error
    if not isinstance(env.action_space, gym.spaces.Box):
        raise SystemExit(f"env_id: {env_id!r} has a {type(env.action_space).__name__} action space, not a Box")
    return env


def main(args: Args) -> dict:
    env = measured_env(args.env_id)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    episodes = 0

    def run(steps: int) -> None:
        nonlocal episodes
        space = env.action_space
        for action in rng.uniform(space.low, space.high, (steps, *space.shape)).astype(space.dtype):
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
                episodes += 1

    run(args.warmup)
    tracemalloc.start()
    readings = []
    start = time.perf_counter()
    chunk = max(1, (args.steps - args.warmup) // args.samples)
    done = args.warmup
    print(f"{'steps':>10s} {'RSS MB':>8s} {'traced KB':>10s} {'episodes':>9s}")
    while done < args.steps:
        run(min(chunk, args.steps - done))
        done += min(chunk, args.steps - done)
        traced, _ = tracemalloc.get_traced_memory()
        readings.append({"steps": done, "rss_mb": rss_mb(), "traced_kb": traced / 1024, "episodes": episodes})
        print(f"{done:10d} {readings[-1]['rss_mb']:8.1f} {readings[-1]['traced_kb']:10.1f} {episodes:9d}")
    tracemalloc.stop()
    first, last = readings[0], readings[-1]
    result = {
        "env_id": args.env_id,
        "steps": done,
        "seconds": time.perf_counter() - start,
        "rss_growth_mb": last["rss_mb"] - first["rss_mb"],
        "traced_growth_kb": last["traced_kb"] - first["traced_kb"],
        "peak_rss_mb": peak_rss_mb(),
        "readings": readings,
    }
    print(
        f"\nfrom {first['steps']} to {last['steps']} steps ({episodes} episodes): "
        f"RSS {first['rss_mb']:.1f} -> {last['rss_mb']:.1f} MB ({result['rss_growth_mb']:+.1f} MB), "
        f"Python allocations {result['traced_growth_kb']:+.1f} KB, peak RSS {result['peak_rss_mb']:.1f} MB"
    )
    if args.json_out:
        args.json_out.write_text(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
