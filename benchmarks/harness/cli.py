"""The entry point the experiment scripts share: parse, check, run the grid, report."""

from __future__ import annotations

import fcntl
import inspect
import json
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import IO, Any, Protocol

import gymnasium as gym

from harness.config import (
    Args,
    Budget,
    CAPQLConfig,
    ExperimentArgs,
    FrontConfig,
    SACConfig,
    parse,
    read_saved,
    save_resumed,
    saved_config_path,
    to_dict,
)
from harness.envs import make_env
from harness.grid import run_grid
from harness.pareto import check_cost, resolve_front
from harness.report import count, write_report
from harness.spec import ArmSpec, Experiment, FinalEvaluation, evaluated_after

Build = Callable[[Args, Path, int], Experiment]
LOCK_FILE = "LOCK"  # locked by the process running the experiment, and naming its PID


def main(args_type: type[Args], presets: Mapping[str, Args], build: Build, argv: Sequence[str] | None = None) -> int:
    """Run an experiment script; the exit status is 0 when every run finished.

    Bad options end with status 2 and a message naming them; a stop (Ctrl-C) with 130, the
    runs' checkpoints kept for ``--resume``; failed runs with 1.
    """
    program = Path(inspect.getfile(args_type)).name  # the script, also when imported (tests)
    try:
        args = parse(args_type, presets, argv, script=program)
        args.check()
        directory, stamp = _experiment_folder(args)
        experiment = build(args, directory, stamp)
        check_experiment(experiment)
    except ValueError as error:
        print(f"{program}: error: {error}", file=sys.stderr)
        return 2
    try:
        if args.resume is None:
            _make_folder(directory, args.output_dir)
        lock = _lock(directory)
    except ValueError as error:
        print(f"{program}: error: {error}", file=sys.stderr)
        return 2
    with lock:
        if args.resume is None:
            config = {"name": experiment.name, "stamp": stamp, "script": program, "args": to_dict(args)}
            saved_config_path(directory).write_text(json.dumps(config, indent=2))
        else:
            save_resumed(directory, args)
        _announce(experiment, args)
        results = run_grid(experiment, args.workers, args.backend, args.ray_address, args.progress)
        report = write_report(experiment)
    print("\n" + report.table + "\n")
    print("Results: " + ", ".join(str(path) for path in report.files))
    return _conclude(experiment, results, sys.argv[0])


def _make_folder(directory: Path, output_dir: Path) -> None:
    """Make the experiment's folder, or a ValueError naming ``output_dir`` (read-only, no permission)."""
    try:
        directory.mkdir(parents=True)
    except OSError as error:
        raise ValueError(f"output_dir {str(output_dir)!r}: the experiment's folder cannot be made ({error})") from None


def _lock(directory: Path) -> IO[str]:
    """Claim the experiment folder for this process: two processes training the same runs would
    overwrite each other's checkpoints and logs. The claim is a lock on the folder's LOCK file,
    which the system releases when the process ends, however it ends; the file names the PID."""
    file = open(directory / LOCK_FILE, "a+")  # noqa: SIM115  (held open for the whole experiment)
    try:
        fcntl.flock(file, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        file.seek(0)
        owner = file.read().strip() or "?"
        file.close()
        raise ValueError(
            f"{directory} is in use by process {owner} (it holds the folder's {LOCK_FILE}): "
            "stop it, or wait for it to end, before resuming"
        ) from None
    file.truncate(0)
    file.write(f"{os.getpid()}\n")
    file.flush()
    return file


def _experiment_folder(args: ExperimentArgs) -> tuple[Path, int]:
    """The folder and stamp: the saved ones when resuming, else ``env__experiment__time``, unused."""
    if args.resume is not None:
        return args.resume, int(read_saved(args.resume)["stamp"])
    stamp = int(time.time())
    while (args.output_dir / f"{args.env_id}__{args.exp_name}__{stamp}").exists():
        stamp += 1
    return args.output_dir / f"{args.env_id}__{args.exp_name}__{stamp}", stamp


def experiment_from_args(
    args: ExperimentArgs,
    directory: Path,
    stamp: int,
    *,
    title: str,
    arms: Sequence[ArmSpec],
    front: FrontConfig | None = None,
    vector_env_id: str | None = None,
    final_evaluations: Mapping[str, FinalEvaluation] | None = None,
) -> Experiment:
    """An :class:`Experiment` from the options every script has, its arms and its evaluations.

    Args:
        args: The parsed options.
        directory: The experiment's folder.
        stamp: Its start time, part of run names.
        title: One line for plots and the summary.
        arms: The arms, in legend order.
        front: Vector-objective evaluation options, for experiments that evaluate on them.
        vector_env_id: The multi-objective environment the evaluation runs on.
        final_evaluations: Evaluations of each trained policy (see ``harness.spec.FinalEvaluation``).
    """
    if not arms:
        raise ValueError("arms must name at least one arm")
    spec = None
    if front is not None:
        front.check()
        env_kwargs = args.parsed_env_kwargs()
        spec = resolve_front(front, vector_env_id, _reward_dim(vector_env_id, env_kwargs), env_kwargs)
        between = steps_between_evaluations(args.budget)
        check_cost(spec, front, between, any(arm.multi_objective for arm in arms))
    return Experiment(
        name=args.exp_name,
        title=title,
        preset=args.preset,
        directory=directory,
        stamp=stamp,
        arms=tuple(arms),
        seeds=tuple(args.seeds),
        chunks=args.budget.chunks,
        chunk_steps=args.budget.chunk_steps,
        eval_every=args.budget.eval_every,
        front=spec,
        wandb_mode=args.wandb_mode,
        wandb_project=args.wandb_project_name,
        wandb_entity=args.wandb_entity,
        torch_threads=args.torch_threads,
        final_window=args.final_window,
        plot_points=args.plot_points,
        config=to_dict(args),
        final_evaluations=dict(final_evaluations or {}),
    )


def steps_between_evaluations(budget: Budget) -> float:
    """Training steps per front evaluation, on average over a run, at the chunks a run evaluates after."""
    chunks = range(1, budget.chunks + 1)
    evaluations = sum(evaluated_after(chunk, budget.chunks, budget.eval_every) for chunk in chunks)
    return budget.chunks * budget.chunk_steps / evaluations


class SACvsCAPQLArgs(Protocol):
    """What Exp. 3's and Exp. 4's arguments share beyond ExperimentArgs."""

    env_id: str
    mo_env_id: str
    sac: SACConfig
    capql: CAPQLConfig

    def parsed_env_kwargs(self) -> dict[str, Any]: ...


def sac_and_capql_arms(args: SACvsCAPQLArgs) -> dict[str, ArmSpec]:
    """SAC on ``args.env_id`` and CAPQL on its twin ``args.mo_env_id``, both evaluated on the twin's
    vector objectives (Exp. 3 and 4)."""
    env_kwargs = args.parsed_env_kwargs()
    return {
        "sac": ArmSpec(
            "sac",
            f"SAC on {args.env_id}",
            "sac",
            args.env_id,
            asdict(args.sac),
            env_kwargs,
            vector_env_id=args.mo_env_id,
        ),
        "capql": ArmSpec(
            "capql",
            f"CAPQL on {args.mo_env_id}",
            "capql",
            args.mo_env_id,
            asdict(args.capql),
            env_kwargs,
            vector_env_id=args.mo_env_id,
        ),
    }


def _reward_dim(env_id: str | None, env_kwargs: Mapping[str, object]) -> int:
    import mo_gymnasium as mo_gym

    import bh_dyn_env  # noqa: F401  (registers the package's environments)

    try:
        env = mo_gym.make(env_id, **env_kwargs)
    except (gym.error.Error, TypeError, ValueError) as error:
        raise ValueError(f"cannot make the multi-objective environment {env_id!r}: {error}") from None
    reward_space = getattr(env.unwrapped, "reward_space", None)
    env.close()
    if reward_space is None:
        raise ValueError(f"{env_id!r} is not multi-objective: its unwrapped env has no reward_space")
    return int(reward_space.shape[0])


def check_experiment(experiment: Experiment) -> None:
    """Make every arm's environments once, so that a bad id, option or wrapper fails here, named;
    and refuse an arm whose learning would never start within the budget, or would overrun its chunks."""
    for arm in experiment.arms:
        starts = arm.hyperparameters.get("learning_starts", 0)
        if starts >= experiment.total_steps:
            raise ValueError(
                f"arm {arm.name}: {arm.algo}.learning_starts ({starts:,}) is not below the run's "
                f"{experiment.total_steps:,} steps (budget.chunks x budget.chunk_steps): it would never train"
            )
        every = arm.hyperparameters.get("train_freq", 1)
        if experiment.chunk_steps % every:
            raise ValueError(
                f"arm {arm.name}: {arm.algo}.train_freq ({every:,}) does not divide budget.chunk_steps "
                f"({experiment.chunk_steps:,}): SB3 collects train_freq steps at a time, past the chunk's end"
            )
        train = _made(arm, vector=False)
        if not arm.multi_objective and hasattr(train.unwrapped, "reward_space"):
            raise ValueError(
                f"arm {arm.name}: {arm.env_id!r} is multi-objective (its unwrapped env declares a reward_space), "
                f"but {arm.algo.upper()} learns from a scalar reward: give its single-objective twin"
            )
        if experiment.evaluates_front(arm):
            evaluation = _made(arm, vector=True)
            if evaluation.observation_space != train.observation_space:
                raise ValueError(
                    f"arm {arm.name}: {arm.vector_env_id} observes {evaluation.observation_space}, but {arm.env_id} "
                    f"observes {train.observation_space}; the arm cannot be evaluated on the vector objectives"
                )
            evaluation.close()
        train.close()


def _made(arm: ArmSpec, vector: bool) -> gym.Env:
    env_id = arm.vector_env_id if vector else arm.env_id
    try:
        return make_env(arm, vector=vector)
    except (gym.error.Error, TypeError, ValueError) as error:
        raise ValueError(f"arm {arm.name}: cannot make {env_id!r} with {dict(arm.env_kwargs)}: {error}") from None


def _announce(experiment: Experiment, args: ExperimentArgs) -> None:
    runs = len(experiment.arms) * len(experiment.seeds)
    print(f"{experiment.title}")
    print(
        f"{args.preset} preset: {count(len(experiment.arms), 'arm')} x {count(len(experiment.seeds), 'seed')} = "
        f"{count(runs, 'run')} of "
        f"{experiment.total_steps:,} steps ({experiment.chunks} x {experiment.chunk_steps:,}), "
        f"backend {args.backend}, W&B {experiment.wandb_mode}"
    )
    print(f"Folder: {experiment.directory}")


def _conclude(experiment: Experiment, results: Sequence[Mapping[str, object]], script: str) -> int:
    statuses = [result["status"] for result in results]
    if experiment.wandb_mode == "offline":
        print(f"W&B offline runs: wandb sync {experiment.directory}/runs/*/wandb/offline-run-*")
    if all(status == "finished" for status in statuses):
        return 0
    unfinished = ", ".join(sorted(set(statuses)))
    print(f"Not finished ({unfinished}); continue with: python {script} --resume {experiment.directory}")
    return 1 if "failed" in statuses else 130
