"""Runs an experiment's arms x seeds in parallel: local worker processes or Ray tasks.

Both backends run the same :func:`~harness.run.run_job` with the same seeds, one torch thread
each by default, so they write identical logs. Progress bars are drawn here from the runs'
``progress.json`` files. Ctrl-C writes the experiment's ``STOP`` file: each run stops after its
step in progress with a checkpoint, and a second Ctrl-C abandons the runs still going.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import multiprocessing
import os
import signal
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from harness.run import STOP_FILE, is_finished, read_json, run_job
from harness.spec import Experiment

POLL_SECONDS = 0.5
Job = tuple[str, int]  # arm name, seed


def run_grid(
    experiment: Experiment, workers: int, backend: str, ray_address: str | None, progress: bool
) -> list[dict[str, Any]]:
    """Run every arm x seed; one result per run (its status and steps), in the experiment's order."""
    jobs = [(arm.name, seed) for arm in experiment.arms for seed in experiment.seeds]
    workers = workers or min(len(jobs), os.cpu_count() or 1)
    stop_file = experiment.directory / STOP_FILE
    stop_file.unlink(missing_ok=True)
    runner = _RayRunner(experiment, workers, ray_address) if backend == "ray" else _LocalRunner(workers)
    bars = _Progress(experiment, jobs, progress)
    try:
        handles = runner.submit(experiment, jobs)
        try:
            return runner.wait(handles, bars.refresh)
        except KeyboardInterrupt:
            stop_file.touch()
            print(
                "\nStopping: each run checkpoints after its current step (Ctrl-C again to abandon them) ...", flush=True
            )
            try:
                return runner.wait(handles, bars.refresh)
            except KeyboardInterrupt:
                runner.abandon()
                return [_abandoned(experiment, job) for job in jobs]
    finally:
        bars.close()
        runner.shutdown()


def _abandoned(experiment: Experiment, job: Job) -> dict[str, Any]:
    """A run whose worker was abandoned: its last status if it had ended, else "abandoned" (its
    status file still says "running"), with the steps of its last checkpoint."""
    arm = experiment.arm(job[0])
    status = read_json(experiment.run_dir(arm, job[1]) / "status.json") or {}
    ended = is_finished(status, experiment) or status.get("status") in ("stopped", "failed")
    return {
        "run": experiment.run_name(arm, job[1]),
        "arm": job[0],
        "seed": job[1],
        "status": status["status"] if ended else "abandoned",
        "steps": status.get("steps", 0),
    }


def _ignore_sigint() -> None:
    """Workers leave Ctrl-C to the grid, which asks them to stop through the STOP file."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _own_wandb_service() -> None:
    """Each run starts its own W&B service instead of the one a parent process advertises.

    W&B passes its service to child processes in ``WANDB_SERVICE``. A run attached to a parent's
    service (a notebook's, a test session's) stays "in use" there when its worker is killed, and
    W&B then refuses the same run id when the run resumes.
    """
    os.environ.pop("WANDB_SERVICE", None)


def _init_worker() -> None:
    """A local worker's setup: Ctrl-C left to the grid, a W&B service of its own."""
    _ignore_sigint()
    _own_wandb_service()


def _failure(experiment: Experiment, job: Job, error: BaseException) -> dict[str, Any]:
    arm = experiment.arm(job[0])
    print(f"run {experiment.run_name(arm, job[1])} failed: {error!r}", file=sys.stderr)
    return {"run": experiment.run_name(arm, job[1]), "arm": job[0], "seed": job[1], "status": "failed"}


class _LocalRunner:
    """A pool of spawned worker processes (spawn: no state is shared with the parent but its environment), a
    fresh one for each run: a run's wall time then includes its own first-use costs (W&B's start, torch's
    compiler imports; seconds), as every other run's does, not only the first run of each process."""

    def __init__(self, workers: int) -> None:
        context = multiprocessing.get_context("spawn")
        self._pool = concurrent.futures.ProcessPoolExecutor(
            workers, mp_context=context, initializer=_init_worker, max_tasks_per_child=1
        )
        self._experiment: Experiment | None = None
        self._jobs: list[Job] = []

    def submit(self, experiment: Experiment, jobs: Sequence[Job]) -> list[concurrent.futures.Future]:
        self._experiment, self._jobs = experiment, list(jobs)
        return [self._pool.submit(run_job, experiment, arm, seed) for arm, seed in jobs]

    def wait(self, futures: list[concurrent.futures.Future], refresh: Callable[[], None]) -> list[dict[str, Any]]:
        pending = set(futures)
        while pending:
            _, pending = concurrent.futures.wait(pending, timeout=POLL_SECONDS)
            refresh()
        return [self._result(future, job) for future, job in zip(futures, self._jobs, strict=True)]

    def _result(self, future: concurrent.futures.Future, job: Job) -> dict[str, Any]:
        error = future.exception()
        return future.result() if error is None else _failure(self._experiment, job, error)

    def abandon(self) -> None:
        for process in multiprocessing.active_children():  # the pool's workers ignore SIGINT
            process.terminate()

    def shutdown(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


def _ray_job(experiment: Experiment, arm: str, seed: int) -> dict[str, Any]:
    """``run_job`` in a Ray worker, which leaves Ctrl-C to the grid as a local worker does."""
    with contextlib.suppress(ValueError):  # not the worker's main thread: Ray delivers no SIGINT there
        _ignore_sigint()
    _own_wandb_service()
    return run_job(experiment, arm, seed)


class _RayRunner:
    """Ray tasks on a local or remote cluster; the harness ships itself as a runtime-env module."""

    def __init__(self, experiment: Experiment, workers: int, address: str | None) -> None:
        try:
            import ray
        except ImportError as error:
            raise ValueError("backend 'ray' needs Ray: pip install 'bh-dyn-env[ray]'") from error
        self._ray = ray
        harness_dir = str(Path(__file__).resolve().parent)
        # A local cluster gets one CPU per worker; a remote one schedules by its own resources.
        ray.init(
            address=address,
            num_cpus=workers if address is None else None,
            runtime_env={"py_modules": [harness_dir]},
            include_dashboard=False,
            log_to_driver=True,
        )
        self._task = ray.remote(num_cpus=experiment.torch_threads, max_calls=1)(_ray_job)  # a fresh worker per run
        self._experiment = experiment
        self._jobs: list[Job] = []

    def submit(self, experiment: Experiment, jobs: Sequence[Job]) -> list[Any]:
        self._jobs = list(jobs)
        shared = self._ray.put(experiment)
        return [self._task.remote(shared, arm, seed) for arm, seed in jobs]

    def wait(self, refs: list[Any], refresh: Callable[[], None]) -> list[dict[str, Any]]:
        pending = list(refs)
        while pending:
            _, pending = self._ray.wait(pending, num_returns=len(pending), timeout=POLL_SECONDS)
            refresh()
        return [self._result(ref, job) for ref, job in zip(refs, self._jobs, strict=True)]

    def _result(self, ref: Any, job: Job) -> dict[str, Any]:
        try:
            return self._ray.get(ref)
        except Exception as error:  # a failed run must not hide the others' results
            return _failure(self._experiment, job, error)

    def abandon(self) -> None:
        self._ray.shutdown()

    def shutdown(self) -> None:
        if self._ray.is_initialized():
            self._ray.shutdown()


class _Progress:
    """One tqdm bar per run, fed from the runs' progress files; plain lines when not on a terminal."""

    def __init__(self, experiment: Experiment, jobs: Sequence[Job], enabled: bool) -> None:
        from tqdm.auto import tqdm

        self._experiment = experiment
        self._files = [experiment.run_dir(experiment.arm(arm), seed) / "progress.json" for arm, seed in jobs]
        self._names = [f"{arm} seed {seed}" for arm, seed in jobs]
        self._interactive = enabled and sys.stderr.isatty()
        self._lines = enabled and not self._interactive
        total = experiment.total_steps
        self._bars = [
            tqdm(total=total, desc=name, position=i, unit="step", dynamic_ncols=True, disable=not self._interactive)
            for i, name in enumerate(self._names)
        ]
        self._last_line = time.monotonic()

    def refresh(self) -> None:
        steps = [(read_json(path) or {}).get("steps", 0) for path in self._files]
        for bar, count in zip(self._bars, steps, strict=True):
            bar.update(count - bar.n)
        if self._lines and time.monotonic() - self._last_line > 60:
            self._last_line = time.monotonic()
            total = self._experiment.total_steps
            line = ", ".join(f"{n} {s}/{total}" for n, s in zip(self._names, steps, strict=True))
            print(f"progress: {line}", flush=True)

    def close(self) -> None:
        for bar in self._bars:
            bar.close()
