"""Exp. 3 of the paper: SB3 SAC on Humanoid-v4 against morl-baselines CAPQL on mo-humanoid-v4.

As the paper's Table I and Fig. 8, SAC learns Gymnasium's Humanoid-v4 and CAPQL learns
MO-Gymnasium's mo-humanoid-v4 (vector reward [forward, control], the healthy reward added to
both); the paper's Sec. V-D names bh-dyn-v0 and mo-bh-dyn-v0 instead, which are Exp. 4. The
package's humanoid variants are selected with ``--env-id`` and ``--mo-env-id``. Both arms log
the paper's four panels (the CAPQL episodic reward is what Humanoid-v4 pays for its steps, the
sum of the ``reward_*`` terms in info, so the two share a scale) and are evaluated on the vector
objectives: CAPQL over a set of weights, SAC as one point on the same axes.

    python benchmarks/exp3_sac_vs_capql_humanoid.py                  # the paper preset (40 x 50k steps)
    python benchmarks/exp3_sac_vs_capql_humanoid.py --preset short   # about 30 minutes on 2 CPU cores
    python benchmarks/exp3_sac_vs_capql_humanoid.py --preset smoke   # the test suite's: under 2 minutes
    python benchmarks/exp3_sac_vs_capql_humanoid.py --help           # every option, with the preset's value
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from harness.cli import experiment_from_args, main, sac_and_capql_arms
from harness.config import SHORT_LEARNING_STARTS, Budget, CAPQLConfig, ExperimentArgs, FrontConfig, SACConfig
from harness.spec import Experiment


@dataclass
class Args(ExperimentArgs):
    """Exp. 3: SB3 SAC on Humanoid-v4 vs morl-baselines CAPQL on mo-humanoid-v4."""

    exp_name: str = "exp3_sac_vs_capql_humanoid"
    """Name of the experiment, in folder and run names."""
    env_id: str = "Humanoid-v4"
    """Single-objective environment SAC trains on."""
    mo_env_id: str = "mo-humanoid-v4"
    """Its multi-objective twin (same observations): CAPQL trains on it, both arms are evaluated on it."""
    arms: tuple[Literal["sac", "capql"], ...] = ("sac", "capql")
    """Arms to run, in legend order."""
    sac: SACConfig = field(default_factory=SACConfig)
    capql: CAPQLConfig = field(default_factory=CAPQLConfig)
    front: FrontConfig = field(default_factory=FrontConfig)

    def check(self) -> None:
        super().check()
        self.sac.check()
        self.capql.check()


PRESETS = {
    "paper": Args(),
    "short": Args(
        preset="short",
        seeds=(0, 1),
        budget=Budget(chunks=3, chunk_steps=10_000),
        sac=SACConfig(learning_starts=SHORT_LEARNING_STARTS),
        front=FrontConfig(n_weights=6, episodes=1),
    ),
    "smoke": Args(
        preset="smoke",
        seeds=(0, 1),
        budget=Budget(chunks=2, chunk_steps=150),
        sac=SACConfig(learning_starts=100, batch_size=32, net_arch=(32, 32)),
        capql=CAPQLConfig(learning_starts=64, batch_size=32, net_arch=(32, 32)),
        front=FrontConfig(n_weights=3, episodes=1, max_episode_steps=50),
    ),
}


def build(args: Args, directory: Path, stamp: int) -> Experiment:
    """The SAC and CAPQL arms, both evaluated on the vector objectives of ``mo_env_id``."""
    arms = sac_and_capql_arms(args)
    return experiment_from_args(
        args,
        directory,
        stamp,
        title=f"Exp. 3: SAC on {args.env_id} vs CAPQL on {args.mo_env_id}",
        arms=[arms[name] for name in args.arms],
        front=args.front,
        vector_env_id=args.mo_env_id,
    )


if __name__ == "__main__":
    sys.exit(main(Args, PRESETS, build))
