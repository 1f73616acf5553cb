"""Exp. 2 of the paper: SB3 SAC on bh-dyn-v0 with and without the LIPM reference trajectory.

With the reference, the reward includes the robustness term (tracking the LIPM gait); the
paper's "without trajectory" ablation is ``use_reference=False``, which removes that term and
leaves the rest of the reward as it is. Both arms log the paper's four panels and every reward
term per episode; the tracking errors are logged in both arms, so the ablation shows how far the
gait learned without the reference strays from it.

    python benchmarks/exp2_sac_reference.py                  # the paper preset (40 x 50k steps)
    python benchmarks/exp2_sac_reference.py --preset short   # about 30 minutes on 2 CPU cores
    python benchmarks/exp2_sac_reference.py --preset smoke   # the test suite's: under 2 minutes
    python benchmarks/exp2_sac_reference.py --help           # every option, with the preset's value
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Literal

from harness.cli import experiment_from_args, main
from harness.config import SHORT_LEARNING_STARTS, Budget, ExperimentArgs, RobustnessConfig, SACConfig, check_makes
from harness.spec import ArmSpec, Experiment

ARM_REFERENCE = {"with_reference": True, "without_reference": False}


@dataclass
class Args(ExperimentArgs):
    """Exp. 2: SB3 SAC on bh-dyn-v0 with and without the LIPM reference trajectory."""

    exp_name: str = "exp2_sac_reference"
    """Name of the experiment, in folder and run names."""
    env_id: str = "bh-dyn-v0"
    """Environment; it must take the use_reference keyword (the package's bipeds do)."""
    arms: tuple[Literal["with_reference", "without_reference"], ...] = ("with_reference", "without_reference")
    """Arms to run, in legend order."""
    sac: SACConfig = field(default_factory=SACConfig)
    robustness: RobustnessConfig = field(default_factory=RobustnessConfig)
    """Robustness and cost of transport of the final policies, under bh_dyn_env.evaluation's perturbations."""

    def check(self) -> None:
        super().check()
        if "use_reference" in self.parsed_env_kwargs():
            raise ValueError("env_kwargs must not set use_reference: the arms set it")
        self.sac.check()
        check_makes([self.env_id], self.parsed_env_kwargs())
        self.robustness.check(self.env_id, self.parsed_env_kwargs())


PRESETS = {
    "paper": Args(),
    "short": Args(
        preset="short",
        seeds=(0, 1),
        budget=Budget(chunks=3, chunk_steps=10_000),
        sac=SACConfig(learning_starts=SHORT_LEARNING_STARTS),
        robustness=RobustnessConfig(episodes=3),
    ),
    "smoke": Args(
        preset="smoke",
        seeds=(0, 1),
        budget=Budget(chunks=2, chunk_steps=150),
        sac=SACConfig(learning_starts=100, batch_size=32, net_arch=(32, 32)),
        robustness=RobustnessConfig(conditions=("nominal", "push_0.6"), episodes=1, max_steps=250),
    ),
}


def build(args: Args, directory: Path, stamp: int) -> Experiment:
    """One SAC arm per setting of ``use_reference``."""
    env_kwargs = args.parsed_env_kwargs()
    arms = [
        ArmSpec(
            name,
            f"SAC {name.replace('_', ' ')}",
            "sac",
            args.env_id,
            asdict(args.sac),
            {**env_kwargs, "use_reference": ARM_REFERENCE[name]},
        )
        for name in args.arms
    ]
    return experiment_from_args(
        args,
        directory,
        stamp,
        title=f"Exp. 2: SAC on {args.env_id} with and without the reference trajectory",
        arms=arms,
        final_evaluations=args.robustness.evaluations(),
    )


if __name__ == "__main__":
    sys.exit(main(Args, PRESETS, build))
