"""Exp. 4 of the paper: SB3 SAC on bh-dyn-v0 against morl-baselines CAPQL on mo-bh-dyn-v0.

The paper asks how single- and multi-objective RL resolve the conflict between robustness
(tracking the LIPM reference) and energy efficiency. SAC learns the scalar reward, which is the
unit-weight scalarization of mo-bh-dyn-v0's vector [forward, robustness, efficiency]; CAPQL
learns a policy conditioned on weights over the three. Both are logged on the paper's four
panels (the CAPQL episodic reward is the scalar reward of its steps, so the two share a scale),
and both are evaluated on the vector objectives: CAPQL over a set of weights (a Pareto front),
SAC as one point on the same axes.

    python benchmarks/exp4_sac_vs_capql.py                   # the paper preset (40 x 50k steps)
    python benchmarks/exp4_sac_vs_capql.py --preset short    # about 30 minutes on 2 CPU cores
    python benchmarks/exp4_sac_vs_capql.py --preset smoke    # the test suite's: under 2 minutes
    python benchmarks/exp4_sac_vs_capql.py --resume runs/bh-dyn-v0__exp4_sac_vs_capql__<stamp>
    python benchmarks/exp4_sac_vs_capql.py --help            # every option, with the preset's value
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from harness.cli import experiment_from_args, main, sac_and_capql_arms
from harness.config import (
    SHORT_LEARNING_STARTS,
    Budget,
    CAPQLConfig,
    ExperimentArgs,
    FrontConfig,
    RobustnessConfig,
    SACConfig,
    check_makes,
)
from harness.spec import Experiment


@dataclass
class Args(ExperimentArgs):
    """Exp. 4: SB3 SAC on bh-dyn-v0 vs morl-baselines CAPQL on mo-bh-dyn-v0."""

    exp_name: str = "exp4_sac_vs_capql"
    """Name of the experiment, in folder and run names."""
    env_id: str = "bh-dyn-v0"
    """Single-objective environment SAC trains on."""
    mo_env_id: str = "mo-bh-dyn-v0"
    """Its multi-objective twin: CAPQL trains on it, and both arms are evaluated on its vector reward."""
    arms: tuple[Literal["sac", "capql"], ...] = ("sac", "capql")
    """Arms to run, in legend order."""
    sac: SACConfig = field(default_factory=SACConfig)
    robustness: RobustnessConfig = field(default_factory=RobustnessConfig)
    """Robustness and cost of transport of the final policies, under bh_dyn_env.evaluation's perturbations."""
    capql: CAPQLConfig = field(default_factory=CAPQLConfig)
    front: FrontConfig = field(default_factory=FrontConfig)

    def check(self) -> None:
        super().check()
        self.sac.check()
        # Each arm's final policy is evaluated on the environment it trains on: CAPQL's is mo_env_id.
        arms = sac_and_capql_arms(self)
        env_ids = list(dict.fromkeys(arms[name].env_id for name in self.arms))
        check_makes(env_ids, self.parsed_env_kwargs())
        for env_id in env_ids:
            self.robustness.check(env_id, self.parsed_env_kwargs())
        self.capql.check()


PRESETS = {
    "paper": Args(),
    "short": Args(
        preset="short",
        seeds=(0, 1),
        budget=Budget(chunks=3, chunk_steps=10_000),
        sac=SACConfig(learning_starts=SHORT_LEARNING_STARTS),
        front=FrontConfig(n_weights=10, episodes=1),
        robustness=RobustnessConfig(episodes=3),
    ),
    "smoke": Args(
        preset="smoke",
        seeds=(0, 1),
        budget=Budget(chunks=2, chunk_steps=150),
        sac=SACConfig(learning_starts=100, batch_size=32, net_arch=(32, 32)),
        capql=CAPQLConfig(learning_starts=64, batch_size=32, net_arch=(32, 32)),
        front=FrontConfig(n_weights=3, episodes=1, max_episode_steps=50),
        robustness=RobustnessConfig(conditions=("nominal", "push_0.6"), episodes=1, max_steps=250),
    ),
}


def build(args: Args, directory: Path, stamp: int) -> Experiment:
    """The SAC and CAPQL arms, both evaluated on the vector objectives of ``mo_env_id``."""
    arms = sac_and_capql_arms(args)
    return experiment_from_args(
        args,
        directory,
        stamp,
        title=f"Exp. 4: SAC on {args.env_id} vs CAPQL on {args.mo_env_id}",
        arms=[arms[name] for name in args.arms],
        front=args.front,
        vector_env_id=args.mo_env_id,
        final_evaluations=args.robustness.evaluations(),
    )


if __name__ == "__main__":
    sys.exit(main(Args, PRESETS, build))
