"""One run: an arm trained with one seed, in chunks, each ending with a checkpoint.

A run's folder holds its logs (``episodes.csv``, ``losses.csv``, ``evals.csv``, ``fronts.csv``,
``tb/``, ``wandb/``), its latest checkpoint, ``status.json``, ``progress.json`` (polled by the
grid for the progress bars), ``timing.json`` and, once trained, ``final.json``. A stop request
(the grid's ``STOP`` file, written on Ctrl-C) ends the run after the step in progress (for an SB3
arm with ``train_freq`` n, after the rollout of n steps in progress) with a checkpoint at that very
step; a killed run resumes from its last chunk's checkpoint.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
import traceback
import uuid
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from harness.envs import EpisodeRecorder, StopRequested, make_env
from harness.logger import ResumePoint, RunLogger
from harness.pareto import FrontEvaluator
from harness.spec import ArmSpec, Experiment, TrainedPolicy, evaluated_after
from harness.trainers import loss_names, make_trainer

STOP_FILE = "STOP"
FINAL = "final.json"  # the final evaluations' figures
CHECKPOINT, CHECKPOINT_NEW, CHECKPOINT_OLD = "checkpoint", "checkpoint.tmp", "checkpoint.old"
EVAL_SEED_OFFSET = 10_000  # evaluation episodes start from other states than training's
PROGRESS_SECONDS = 1.0


def write_json(path: Path, data: Any) -> None:
    """Write JSON atomically, so a reader (or a kill) never sees half a file."""
    temporary = path.with_name(f".{path.name}.tmp")
    temporary.write_text(json.dumps(data, indent=2))
    os.replace(temporary, path)


def _finite_or_none(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def read_json(path: Path) -> dict[str, Any] | None:
    return json.loads(path.read_text()) if path.is_file() else None


def latest_checkpoint(run_dir: Path) -> tuple[Path, dict[str, Any]] | None:
    """The newest complete checkpoint and its state (the old one survives a crash mid-swap)."""
    for name in (CHECKPOINT, CHECKPOINT_OLD):
        state = read_json(run_dir / name / "state.json")
        if state is not None:
            return run_dir / name, state
    return None


def is_finished(status: Mapping[str, Any], experiment: Experiment) -> bool:
    """Whether a run's status says it trained the whole budget: one finished short of a grown budget has not."""
    return status.get("status") == "finished" and status.get("steps") == experiment.total_steps


def run_job(experiment: Experiment, arm_name: str, seed: int) -> dict[str, Any]:
    """Train one arm with one seed to the budget, continuing from its checkpoint if it has one."""
    arm = experiment.arm(arm_name)
    run_dir = experiment.run_dir(arm, seed)
    status = read_json(run_dir / "status.json") or {}
    summary = {"run": run_dir.name, "arm": arm.name, "seed": seed}
    if is_finished(status, experiment):
        return {**summary, **status}
    if (experiment.directory / STOP_FILE).exists():
        return {**summary, "status": "not started", "steps": status.get("steps", 0)}
    session = None
    try:
        session = _Session(experiment, arm, seed)
        outcome = session.run()
    except Exception:
        steps = session.steps if session else status.get("steps", 0)
        failed = {"status": "failed", "steps": steps, "pid": os.getpid(), "error": traceback.format_exc()}
        write_json(run_dir / "status.json", failed)
        raise
    finally:
        if session is not None:
            session.close()
    return {**summary, "status": outcome, "steps": session.steps}


class _Heartbeat:
    """Runs before every environment step: honours a stop request at a multiple of ``stop_every`` steps,
    and every PROGRESS_SECONDS flushes the logs (so they can be watched live) and refreshes progress.json.

    ``stop_every`` is an SB3 arm's ``train_freq``: stopped between its rollouts, a resumed run collects
    whole rollouts to its chunk's end, where one stopped within a rollout would overrun it.
    """

    def __init__(
        self, stop_file: Path, progress_file: Path, total: int, flush: Callable[[], None], stop_every: int = 1
    ) -> None:
        self._stop_file = stop_file
        self._progress_file = progress_file
        self._total = total
        self._flush = flush
        self._stop_every = stop_every
        self._last = 0.0

    def __call__(self, steps: int) -> None:
        if steps % self._stop_every == 0 and self._stop_file.exists():
            self.write(steps)
            raise StopRequested
        now = time.monotonic()
        if now - self._last >= PROGRESS_SECONDS:
            self.write(steps)
            self._last = now

    def write(self, steps: int) -> None:
        self._flush()
        write_json(self._progress_file, {"steps": steps, "total": self._total})


class _Session:
    """One process's share of a run: from its checkpoint (or the start) to the budget or a stop."""

    def __init__(self, experiment: Experiment, arm: ArmSpec, seed: int) -> None:
        import torch

        self._experiment, self._arm, self._seed = experiment, arm, seed
        self._dir = experiment.run_dir(arm, seed)
        checkpoint = latest_checkpoint(self._dir)
        if checkpoint is None and self._dir.exists():
            shutil.rmtree(self._dir)  # a session killed before its first checkpoint: start afresh
        self._dir.mkdir(parents=True, exist_ok=True)
        state = checkpoint[1] if checkpoint else {}
        self._state = {
            "steps": int(state.get("steps", 0)),
            "train_seconds": float(state.get("train_seconds", 0.0)),
            "eval_seconds": float(state.get("eval_seconds", 0.0)),
            "wall_seconds": float(state.get("wall_seconds", 0.0)),
            "sessions": int(state.get("sessions", 0)) + 1,
            "wandb_id": state.get("wandb_id") or uuid.uuid4().hex[:12],
        }
        self._earlier_wall = self._state["wall_seconds"]  # of the sessions before this one
        self._final_seconds: float | None = None
        self._started = time.perf_counter()
        torch.set_num_threads(experiment.torch_threads)
        self._write_status("running")

        front = experiment.front
        names = front.objective_names if experiment.evaluates_front(arm) else ()
        env = make_env(arm)
        resume = ResumePoint(self._state["steps"], state["recorder"]["episodes"]) if checkpoint else None
        self.logger = RunLogger(experiment, arm, seed, loss_names(arm), names, self._state["wandb_id"], resume)
        progress = self._dir / "progress.json"
        self._heartbeat = _Heartbeat(
            experiment.directory / STOP_FILE,
            progress,
            experiment.total_steps,
            self.logger.flush,
            arm.hyperparameters.get("train_freq", 1),
        )
        self._env = EpisodeRecorder(env, self.logger.episode, self._heartbeat)
        # CAPQL's train() only records a reference point: evaluating is the harness's business.
        ref_point = np.asarray(front.ref_point if front else (0.0,), dtype=float)
        self._trainer = make_trainer(arm, self._env, seed, self.logger.losses, experiment.total_steps, ref_point)
        if checkpoint:
            self._trainer.load(checkpoint[0], state["trainer"], seed + self._state["steps"])
            self._env.restore(state["recorder"])
        self._evaluator = None
        if experiment.evaluates_front(arm):
            self._evaluator = FrontEvaluator(
                front,
                lambda: make_env(arm, vector=True, max_episode_steps=front.max_episode_steps),
                EVAL_SEED_OFFSET + seed,
            )

    @property
    def steps(self) -> int:
        return self._state["steps"]

    def run(self) -> str:
        """Train chunk by chunk; ``finished`` or ``stopped``."""
        if self._state["steps"] < self._experiment.total_steps:
            self._remove_final_outputs()
        while self._state["steps"] < self._experiment.total_steps:
            if not self._train_chunk():
                self._write_status("stopped")
                return "stopped"
        self._final_evaluations()
        self._write_status("finished")
        return "finished"

    def _train_chunk(self) -> bool:
        """Train to the end of the current chunk, evaluate if due, checkpoint; False if stopped."""
        chunk_steps = self._experiment.chunk_steps
        start = self._trainer.steps
        chunk_end = (start // chunk_steps + 1) * chunk_steps
        began = time.perf_counter()
        stopped = False
        try:
            self._trainer.learn(chunk_end - start)
        except StopRequested:
            stopped = True
        elapsed = time.perf_counter() - began
        steps = self._trainer.steps
        if not stopped and steps != chunk_end:
            raise RuntimeError(f"{self._arm.algo} stopped at step {steps}, its chunk ends at {chunk_end}")
        self._state["steps"] = steps
        self._state["train_seconds"] += elapsed
        if steps > start:
            self.logger.speed(steps, (steps - start) / elapsed)
        if not stopped and self._evaluation_due(steps):
            self._evaluate(steps)
        self._checkpoint()
        return not stopped

    def _evaluation_due(self, step: int) -> bool:
        experiment = self._experiment
        chunk = step // experiment.chunk_steps  # steps at a chunk's end
        return self._evaluator is not None and evaluated_after(chunk, experiment.chunks, experiment.eval_every)

    def _evaluate(self, step: int) -> None:
        result = self._evaluator(self._trainer.model, self._arm.multi_objective)
        self._state["eval_seconds"] += result.seconds
        self.logger.evaluation(step, result)

    def _checkpoint(self) -> None:
        """Write the checkpoint beside the old one, then swap, so one complete checkpoint always exists."""
        if self._env.steps != self._trainer.steps:
            raise RuntimeError(
                f"step counts disagree: recorder {self._env.steps}, {self._arm.algo} {self._trainer.steps}"
            )
        self.logger.flush()  # every row up to this step is on disk before the checkpoint names it
        new, current, old = (self._dir / name for name in (CHECKPOINT_NEW, CHECKPOINT, CHECKPOINT_OLD))
        shutil.rmtree(new, ignore_errors=True)
        new.mkdir()
        trainer_state = self._trainer.save(new)
        self._state["wall_seconds"] = self._wall_seconds()
        write_json(new / "state.json", {**self._state, "trainer": trainer_state, "recorder": self._env.state()})
        shutil.rmtree(old, ignore_errors=True)
        if current.exists():
            current.rename(old)
        new.rename(current)
        shutil.rmtree(old, ignore_errors=True)
        self._heartbeat.write(self._state["steps"])
        self._write_status("running")
        self._write_timing()

    def _wall_seconds(self) -> float:
        return self._earlier_wall + time.perf_counter() - self._started

    def _remove_final_outputs(self) -> None:
        """A finished run that trains on (its budget grown) outdates its final figures and reports:
        they go, until it finishes again, so that a stop leaves none of the earlier policy's."""
        evaluations = self._experiment.final_evaluations.values()
        for name in [FINAL, *(name for evaluation in evaluations for name in getattr(evaluation, "outputs", ()))]:
            (self._dir / name).unlink(missing_ok=True)

    def _final_evaluations(self) -> None:
        arm = self._arm
        dim = len(self._experiment.front.ref_point) if arm.multi_objective and self._experiment.front else None
        weights = tuple([1.0 / dim] * dim) if dim else None
        policy = TrainedPolicy(arm, self._seed, self._trainer.steps, self._trainer.model, weights, self._dir)
        results: dict[str, Mapping[str, float]] = {}
        began = time.perf_counter()
        for name, evaluation in self._experiment.final_evaluations.items():
            # An undefined figure (a cost of transport without progress) is null: JSON has no NaN.
            results[name] = {key: _finite_or_none(value) for key, value in evaluation(policy).items()}
        write_json(self._dir / FINAL, results)
        self._final_seconds = time.perf_counter() - began
        self._state["wall_seconds"] = self._wall_seconds()
        self._write_timing()

    def _write_status(self, status: str) -> None:
        """The run's state and steps, and the worker process that ran it (to find a stuck run's process)."""
        write_json(self._dir / "status.json", {"status": status, "steps": self._state["steps"], "pid": os.getpid()})

    def _write_timing(self) -> None:
        train, evaluation = self._state["train_seconds"], self._state["eval_seconds"]
        write_json(
            self._dir / "timing.json",
            {
                "steps": self._state["steps"],
                "train_seconds": train,
                "eval_seconds": evaluation,
                "eval_share": evaluation / (train + evaluation) if train + evaluation else 0.0,
                "wall_seconds": self._state["wall_seconds"],
                "sessions": self._state["sessions"],
                "steps_per_second": self._state["steps"] / train if train else 0.0,
                # The final evaluations' time, apart from eval_share's (none until they ran).
                "final_eval_seconds": self._final_seconds,
            },
        )

    def close(self) -> None:
        self.logger.close()
        self._env.close()
        if self._evaluator is not None:
            self._evaluator.close()
