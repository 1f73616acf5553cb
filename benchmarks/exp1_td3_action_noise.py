"""Exp. 1 of the paper: SB3 TD3 on the humanoid, with and without action noise.

Three arms: TD3 with no noise at all; TD3 with SB3's ``NormalActionNoise`` (sigma 0.1 of the
half-range) as exploration noise, as the paper's code configures it; and TD3 whose actions reach
the simulator through ``bh_dyn_env.wrappers.ActionNoise`` (actuator noise, sigma 0.1 of each
action's half-range), which is what the paper's text describes. All three log the paper's four
panels and every reward term per episode.

    python benchmarks/exp1_td3_action_noise.py                  # the paper preset (40 x 50k steps)
    python benchmarks/exp1_td3_action_noise.py --preset short   # about 30 minutes on 2 CPU cores
    python benchmarks/exp1_td3_action_noise.py --preset smoke   # the test suite's: under 2 minutes
    python benchmarks/exp1_td3_action_noise.py --help           # every option, with the preset's value
"""

from __future__ import annotations

import math
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Literal

from harness.cli import experiment_from_args, main
from harness.config import SHORT_LEARNING_STARTS, Budget, ExperimentArgs, TD3Config
from harness.spec import ArmSpec, Experiment, WrapperSpec

ACTION_NOISE = "bh_dyn_env.wrappers:ActionNoise"
Arm = Literal["no_noise", "exploration_noise", "actuator_noise"]


@dataclass
class Args(ExperimentArgs):
    """Exp. 1: SB3 TD3 on the humanoid without noise, with exploration noise, with actuator noise."""

    exp_name: str = "exp1_td3_action_noise"
    """Name of the experiment, in folder and run names."""
    env_id: str = "Humanoid-v4"
    """Environment (the paper: Humanoid-v4; the package's humanoid variants work too)."""
    arms: tuple[Arm, ...] = ("no_noise", "exploration_noise", "actuator_noise")
    """Arms to run, in legend order."""
    exploration_sigma: float = 0.1
    """Standard deviation of SB3's NormalActionNoise in the exploration-noise arm (the paper's code: 0.1)."""
    actuator_sigma: float = 0.1
    """ActionNoise sigma of the actuator-noise arm, a fraction of each action's half-range."""
    td3: TD3Config = field(default_factory=TD3Config)

    def check(self) -> None:
        super().check()
        for name in ("exploration_sigma", "actuator_sigma"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        self.td3.check()


PRESETS = {
    "paper": Args(),
    "short": Args(
        preset="short",
        seeds=(0, 1),
        budget=Budget(chunks=3, chunk_steps=10_000),
        td3=TD3Config(learning_starts=SHORT_LEARNING_STARTS),
    ),
    "smoke": Args(
        preset="smoke",
        seeds=(0, 1),
        budget=Budget(chunks=2, chunk_steps=150),
        td3=TD3Config(learning_starts=100, batch_size=32, net_arch=(32, 32)),
    ),
}


def build(args: Args, directory: Path, stamp: int) -> Experiment:
    """The three TD3 arms on ``env_id``."""
    env_kwargs = args.parsed_env_kwargs()
    td3 = asdict(args.td3)
    arms = {
        "no_noise": ArmSpec("no_noise", "TD3, no noise", "td3", args.env_id, td3, env_kwargs),
        "exploration_noise": ArmSpec(
            "exploration_noise",
            f"TD3, exploration noise {args.exploration_sigma}",
            "td3",
            args.env_id,
            td3,
            env_kwargs,
            exploration_sigma=args.exploration_sigma,
        ),
        "actuator_noise": ArmSpec(
            "actuator_noise",
            f"TD3, actuator noise {args.actuator_sigma}",
            "td3",
            args.env_id,
            td3,
            env_kwargs,
            wrappers=(WrapperSpec(ACTION_NOISE, {"sigma": args.actuator_sigma}),),
        ),
    }
    return experiment_from_args(
        args,
        directory,
        stamp,
        title=f"Exp. 1: TD3 on {args.env_id} with and without action noise",
        arms=[arms[name] for name in args.arms],
    )


if __name__ == "__main__":
    sys.exit(main(Args, PRESETS, build))
