"""Long runs behave: Ctrl-C keeps a checkpoint at the step reached, a killed run resumes from its
last chunk, and the resumed logs have no lost or duplicated steps; final evaluations plug in."""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT / "benchmarks"
SCRIPT = BENCHMARKS / "exp4_sac_vs_capql.py"
CHUNKS, CHUNK_STEPS = 3, 500
TOTAL = CHUNKS * CHUNK_STEPS
ARMS = ("sac", "capql")


def start(*args: str) -> subprocess.Popen:
    """The script in its own process group, so that signals reach it and its workers as from a terminal."""
    env = {**os.environ, "MUJOCO_GL": "egl", "WANDB_SILENT": "true"}
    # A W&B service advertised by the caller, as wandb in a notebook or in this test session does:
    # runs must start their own (a killed run stays "in use" in a shared one), and this token fails any that uses it.
    env["WANDB_SERVICE"] = "inherited-from-the-caller"
    command = [sys.executable, str(SCRIPT), *args]
    # A shell that starts pytest in the background makes it ignore SIGINT, which exec hands on to the
    # script, whose Python then never raises KeyboardInterrupt; the script takes Ctrl-C as from a terminal.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        output = {"stdout": subprocess.PIPE, "stderr": subprocess.STDOUT, "text": True}
        return subprocess.Popen(command, cwd=ROOT, env=env, start_new_session=True, **output)
    finally:
        signal.signal(signal.SIGINT, previous)


def read(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return {}


def run_dir(folder: Path, arm: str) -> Path:
    return next(d for d in (folder / "runs").iterdir() if f"-{arm}__" in d.name)


def wait_for(condition, process: subprocess.Popen, timeout: float = 400) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if process.poll() is not None:
            pytest.fail(f"the script ended early:\n{process.stdout.read()[-3000:]}")
        if time.monotonic() > deadline:
            pytest.fail("the run did not reach the point to interrupt it")
        time.sleep(0.1)


def steps(folder: Path, arm: str, name: str) -> int:
    """Steps in the run's progress file, or of its checkpoint."""
    try:
        directory = run_dir(folder, arm)
    except (StopIteration, FileNotFoundError):
        return 0
    path = directory / ("progress.json" if name == "progress" else "checkpoint/state.json")
    return int(read(path).get("steps", 0))


def logged_beyond(folder: Path, arm: str) -> bool:
    """Whether the run's episode log on disk has rows past its checkpoint."""
    checkpoint = steps(folder, arm, "checkpoint")
    return any(int(row["step"]) > checkpoint for row in rows(run_dir(folder, arm) / "episodes.csv")[-5:])


def resume_points(folder: Path) -> dict[str, tuple[int, int]]:
    """Per unfinished arm, the step its checkpoint holds and the length of the episode in progress there."""
    points = {}
    for arm in ARMS:
        directory = run_dir(folder, arm)
        if read(directory / "status.json").get("status") != "finished":
            recorder = read(directory / "checkpoint" / "state.json")["recorder"]
            points[arm] = (recorder["steps"], recorder["episode"]["length"])
    return points


def rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as file:
        return list(csv.DictReader(file))


def test_interrupted_and_killed_runs_resume_without_lost_or_duplicated_steps(tmp_path):
    """Ctrl-C, resume, SIGKILL, resume: every step is logged exactly once, in CSV and TensorBoard."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    began = time.monotonic()
    budget = ["--budget.chunks", str(CHUNKS), "--budget.chunk-steps", str(CHUNK_STEPS)]
    process = start("--preset", "smoke", "--output-dir", str(tmp_path), "--seeds", "0", *budget)
    folder = lambda: next(tmp_path.iterdir(), tmp_path)  # noqa: E731
    wait_for(lambda: all(steps(folder(), arm, "progress") >= 200 for arm in ARMS), process)
    os.killpg(process.pid, signal.SIGINT)
    output, _ = process.communicate(timeout=300)
    assert process.returncode == 130, output[-3000:]
    assert "--resume" in output and "| sac |" in output  # the report of what is done, and how to go on
    experiment = folder()
    for arm in ARMS:
        # A stop checkpoints at the very step reached, mid-chunk.
        assert json.loads((run_dir(experiment, arm) / "status.json").read_text())["status"] == "stopped"
        assert 200 <= steps(experiment, arm, "checkpoint") < TOTAL
    resumed = [resume_points(experiment)]

    process = start("--resume", str(experiment))
    target = "capql"  # killed after a chunk's checkpoint, with rows logged beyond it
    wait_for(
        lambda: steps(experiment, target, "checkpoint") >= CHUNK_STEPS and logged_beyond(experiment, target), process
    )
    os.killpg(process.pid, signal.SIGKILL)
    process.wait(timeout=60)
    assert steps(experiment, target, "checkpoint") < TOTAL
    resumed.append(resume_points(experiment))
    assert target in resumed[-1]

    process = start("--resume", str(experiment))
    output, _ = process.communicate(timeout=600)
    assert process.returncode == 0, output[-3000:]
    for arm in ARMS:
        directory = run_dir(experiment, arm)
        status = json.loads((directory / "status.json").read_text())
        assert (status["status"], status["steps"]) == ("finished", TOTAL)
        episodes = rows(directory / "episodes.csv")
        previous = 0
        for episode in episodes:
            assert int(episode["step"]) - previous == int(episode["length"]), (arm, episode)
            previous = int(episode["step"])
        partial = json.loads((directory / "checkpoint" / "state.json").read_text())["recorder"]["episode"]["length"]
        assert previous + partial == TOTAL
        # The episode in progress at a resume is logged as cut there; one that had just ended leaves none,
        # and so does a resume at the last step (killed after its training, before its report): no step
        # follows, and the episode running at a run's end is never logged.
        for point in resumed:
            if arm in point:
                step, length = point[arm]
                cut = [int(e["length"]) for e in episodes if e["end"] == "cut" and int(e["step"]) == step]
                assert cut == ([length] if length and step < TOTAL else []), (arm, step, length, cut)
        loss_steps = [int(r["step"]) for r in rows(directory / "losses.csv")]
        assert loss_steps == list(range(loss_steps[0], TOTAL + 1, 100))
        eval_steps = [int(r["step"]) for r in rows(directory / "evals.csv")]
        assert eval_steps == list(range(CHUNK_STEPS, TOTAL + 1, CHUNK_STEPS))
        accumulator = EventAccumulator(str(directory / "tb"))
        accumulator.Reload()
        complete = [int(e["step"]) for e in episodes if e["end"] != "cut"]
        assert [e.step for e in accumulator.Scalars("charts/episodic_length")] == complete
        assert [e.step for e in accumulator.Scalars("losses/critic_loss")] == loss_steps
        assert [e.step for e in accumulator.Scalars("eval/hypervolume")] == eval_steps
        assert len(list((directory / "wandb").glob("offline-run-*"))) == 1  # the replayed one
    timing = json.loads((run_dir(experiment, target) / "timing.json").read_text())
    assert timing["sessions"] == 3 and timing["steps"] == TOTAL
    # Wall time adds up the sessions: more than the training, less than the test took.
    assert timing["train_seconds"] < timing["wall_seconds"] < time.monotonic() - began
    metrics = json.loads((experiment / "metrics.json").read_text())
    assert metrics["complete"] and metrics["arms"]["capql"]["seeds"]["0"]["steps"] == TOTAL


@pytest.fixture
def harness(monkeypatch):
    """The benchmarks folder on sys.path for one test, as the scripts put it there, for the harness and exp2."""
    monkeypatch.syspath_prepend(str(BENCHMARKS))


def exp2_smoke(directory: Path, seed: int):
    """Exp. 2's smoke experiment in ``directory``, its with-reference arm only, for one seed."""
    import exp2_sac_reference as exp2
    from harness.config import parse

    args = parse(exp2.Args, exp2.PRESETS, ["--preset", "smoke", "--seeds", str(seed), "--arms", "with_reference"])
    return exp2.build(args, directory, 1)


class WritingProbe:
    """A final evaluation that takes 0.3 s and writes a file into the run folder, and names it."""

    outputs = ("probe.txt",)

    def __call__(self, policy) -> dict[str, float]:
        time.sleep(0.3)
        (policy.directory / "probe.txt").write_text(str(policy.steps))
        return {"steps": policy.steps}


def test_a_resume_whose_first_step_is_sampled_logs_that_steps_losses(tmp_path, harness):
    """SB3 stopped at step 99 and resumed logs losses at step 100, those of the update before the stop, as an
    unbroken run would. The resumed logger held none before its first update, and the row was lost."""
    import gymnasium as gym
    from harness.spec import ArmSpec
    from harness.trainers import SB3Trainer

    hyperparameters = {"net_arch": [8], "buffer_size": 1000, "batch_size": 8, "learning_starts": 10}
    arm = ArmSpec("sac", "SAC", "sac", "bh-dyn-v0", hyperparameters)
    logged = []

    def trainer() -> SB3Trainer:
        return SB3Trainer(arm, gym.make("bh-dyn-v0"), 0, lambda step, values: logged.append((step, values)), 200)

    stopped = trainer()
    stopped.learn(99)
    state = json.loads(json.dumps(stopped.save(tmp_path)))  # as the checkpoint's state.json holds it
    resumed = trainer()
    resumed.load(tmp_path, state, 1)
    resumed.learn(1)
    assert [step for step, _ in logged] == [100]
    before_stop = {name: state["losses"][name] for name in ("actor_loss", "critic_loss", "ent_coef")}
    assert {name: logged[0][1][name] for name in before_stop} == before_stop


def test_a_stop_within_a_rollout_waits_for_its_end_and_the_resume_finishes(tmp_path, harness, monkeypatch):
    """With train_freq 3, a stop asked for at step 7 lands at step 9, between two rollouts, and the resumed run
    collects whole rollouts to each chunk's end. Stopped at step 7, the resume overran its chunk (to 151) and
    failed."""
    import exp2_sac_reference as exp2
    from harness import run
    from harness.config import parse

    arguments = ["--preset", "smoke", "--seeds", "0", "--arms", "with_reference", "--sac.train-freq", "3"]
    experiment = exp2.build(parse(exp2.Args, exp2.PRESETS, [*arguments, "--robustness.no-enabled"]), tmp_path, 1)
    stop = experiment.directory / run.STOP_FILE
    beat = run._Heartbeat.__call__

    def asked_at_step_7(self, steps: int) -> None:
        if steps == 7:
            stop.touch()
        beat(self, steps)

    monkeypatch.setattr(run._Heartbeat, "__call__", asked_at_step_7)
    session = run._Session(experiment, experiment.arms[0], 0)
    try:
        assert session.run() == "stopped"
    finally:
        session.close()
    checkpoint = json.loads((experiment.run_dir(experiment.arms[0], 0) / "checkpoint" / "state.json").read_text())
    assert checkpoint["steps"] == 9
    stop.unlink()
    assert run.run_job(experiment, "with_reference", 0)["status"] == "finished"
    status = json.loads((experiment.run_dir(experiment.arms[0], 0) / "status.json").read_text())
    assert status["steps"] == experiment.total_steps


def test_training_on_past_a_finish_removes_the_final_outputs(tmp_path, harness):
    """A finished run given more chunks drops its final.json and its evaluations' files; stopped, it reports none."""
    from harness.report import write_report
    from harness.run import STOP_FILE, _Session, run_job

    built = exp2_smoke(tmp_path / "experiment", 0)  # with the smoke preset's robustness evaluation
    base = dataclasses.replace(built, final_evaluations={**built.final_evaluations, "p": WritingProbe()})
    first = dataclasses.replace(base, chunks=1)
    assert run_job(first, "with_reference", 0)["status"] == "finished"
    folder = first.run_dir(first.arms[0], 0)
    outputs = ("final.json", "probe.txt", "robustness.json", "robustness.png")
    assert all((folder / name).is_file() for name in outputs) and (folder / "probe.txt").read_text() == "150"
    assert json.loads((folder / "timing.json").read_text())["final_eval_seconds"] >= 0.3  # the probe's sleep
    write_report(first)
    plot = first.directory / "robustness.png"
    assert plot.is_file()
    longer = dataclasses.replace(base, chunks=3)
    session = _Session(longer, longer.arms[0], 0)
    (longer.directory / STOP_FILE).touch()  # the extension stops at its first step
    try:
        assert session.run() == "stopped"
    finally:
        session.close()
    write_report(longer)
    assert not any((folder / name).exists() for name in outputs)
    assert not plot.exists()  # no run has a report now, so neither has the experiment


def probe_evaluation(policy) -> dict[str, float]:
    """A final evaluation: the steps trained and the first action of the policy on a zero observation."""
    import numpy as np

    obs = np.zeros(policy.model.observation_space.shape, dtype=np.float32)
    action = policy.model.predict(obs, deterministic=True)[0]
    return {"steps": policy.steps, "action_0": float(action[0]), "seed": policy.seed}


def test_final_evaluations_plug_in(tmp_path, harness):
    """A final evaluation gets each trained policy; its metrics reach final.json, metrics.json and the table."""
    from harness.report import write_report
    from harness.run import run_job

    base = exp2_smoke(tmp_path / "experiment", 3)
    experiment = dataclasses.replace(base, chunks=1, final_evaluations={"probe": probe_evaluation})
    result = run_job(experiment, "with_reference", 3)
    report = write_report(experiment)
    assert result["status"] == "finished" and result["steps"] == 150
    final = json.loads((experiment.run_dir(experiment.arms[0], 3) / "final.json").read_text())
    assert final["probe"]["steps"] == 150 and final["probe"]["seed"] == 3
    assert -1.0 <= final["probe"]["action_0"] <= 1.0
    summary = report.metrics["arms"]["with_reference"]["summary"]["final"]
    assert summary["probe.steps"] == {"mean": 150.0, "std": None, "n": 1}
    assert "probe.action_0" in report.table


@pytest.mark.parametrize(
    "written, reported",
    [
        (None, "abandoned"),  # never started
        ({"status": "running", "steps": 300}, "abandoned"),  # killed mid-chunk: its file still says running
        ({"status": "stopped", "steps": 300}, "stopped"),
        ({"status": "finished", "steps": 300}, "finished"),  # the smoke preset's budget
        ({"status": "finished", "steps": 150}, "abandoned"),  # finished a smaller budget, not yet started on this one
        ({"status": "stopped", "steps": 150}, "stopped"),
        ({"status": "failed", "steps": 150}, "failed"),
    ],
)
def test_abandoned_runs_say_so(tmp_path, harness, written, reported):
    """After a second Ctrl-C each run reports how it ended, and an interrupted one "abandoned", not "running"."""
    from harness.grid import _abandoned
    from harness.run import write_json

    experiment = exp2_smoke(tmp_path / "experiment", 0)
    run_dir = experiment.run_dir(experiment.arms[0], 0)
    if written is not None:
        run_dir.mkdir(parents=True)
        write_json(run_dir / "status.json", written)
    result = _abandoned(experiment, ("with_reference", 0))
    assert result["status"] == reported
    assert result["steps"] == (written or {}).get("steps", 0)
