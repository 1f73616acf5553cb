"""Instructions per step of bh-dyn-v0 against its physics floor, counted by Callgrind.

Timings on a shared machine move by several percent between runs; instruction counts far less.
This runs perf_env.py's workload (the same actions from the same states) under
``valgrind --tool=callgrind``, through the unwrapped env and through raw ``mj_step``, each with
``--steps`` steps and with none, and prints the difference per step: what one step executes,
start-up and workload recording excluded. Every child runs with one hash seed; garbage
collections land where they will, so short counts scatter: keep ``--steps`` at its default.
Needs valgrind (Debian: ``apt-get install valgrind``) that can run MuJoCo's library: Debian 12's
valgrind 3.19 runs MuJoCo 4.0.1 and 4.1.0 but stops at an instruction of 4.2.0's, which the
script names.

    python benchmarks/step_instructions.py                # 1000 steps (about 5 minutes)
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path

import tyro

HERE = Path(__file__).resolve().parent
WORKLOAD = 1000  # steps recorded; every counted run replays a prefix of the same workload
CHILD = """
import sys
sys.path.insert(0, {here!r})
import mo_gymnasium as mo_gym
import perf_env
actions, resets, _ = perf_env.record_workload("bh-dyn-v0", {workload})
env = mo_gym.make("bh-dyn-v0").unwrapped
n = {steps}
run = perf_env.time_env if {mode!r} == "env" else perf_env.time_floor
run(env, actions[:n], {{k: v for k, v in resets.items() if k <= n}})
"""


@dataclass
class Args:
    """Size of the count."""

    steps: int = WORKLOAD
    """Steps counted per mode (at most the recorded workload's length)."""


def instructions(mode: str, steps: int) -> int:
    """Instructions Callgrind collects for a child replaying ``steps`` steps in ``mode``."""
    code = CHILD.format(here=str(HERE), workload=WORKLOAD, steps=steps, mode=mode)
    with tempfile.TemporaryDirectory() as folder:
        command = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={folder}/out", sys.executable, "-c", code]
        # One hash seed for every child: the interpreter's start-up count moves by 100 K or more between seeds.
        env = {**os.environ, "PYTHONHASHSEED": "0"}
        result = subprocess.run(command, capture_output=True, text=True, env=env)
    if result.returncode != 0:
        raise SystemExit(failure_message(result))
    match = re.search(r"Collected\s*:\s*(\d+)", result.stderr)
    if match is None:
        raise RuntimeError(f"no instruction count in valgrind's output:\n{result.stderr[-2000:]}")
    return int(match.group(1))


def failure_message(result: subprocess.CompletedProcess) -> str:
    """What stopped a counted child, from valgrind's output: its CPU emulation, or the child itself."""
    unhandled = re.search(r"unhandled instruction bytes: [0-9A-Fa-fx ]+", result.stderr)
    if unhandled is not None:
        # MuJoCo 4.2.0's wheel carries vector instructions that Debian 12's valgrind 3.19 cannot decode.
        return (
            f"valgrind cannot run MuJoCo {version('mujoco')} ({unhandled.group(0).strip()}): count with a valgrind "
            "that decodes it, or with a MuJoCo whose library it can run (4.0.1 and 4.1.0 run under valgrind 3.19)"
        )
    return f"the counted child failed (exit status {result.returncode}):\n{result.stderr[-2000:]}"


def main(args: Args) -> dict[str, float]:
    if shutil.which("valgrind") is None:
        raise SystemExit("valgrind is not installed (Debian: apt-get install valgrind)")
    if not 0 < args.steps <= WORKLOAD:
        raise SystemExit(f"--steps must be between 1 and {WORKLOAD}, got {args.steps}")
    per_step = {}
    for mode in ("floor", "env"):
        per_step[mode] = (instructions(mode, args.steps) - instructions(mode, 0)) / args.steps
        print(f"{mode:5s} {per_step[mode]:12,.0f} instructions per step")
    overhead, ratio = per_step["env"] - per_step["floor"], per_step["floor"] / per_step["env"]
    print(f"env overhead {overhead:,.0f} instructions per step; floor / env = {ratio:.3f}")
    return per_step


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
