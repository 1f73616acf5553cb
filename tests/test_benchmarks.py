"""The benchmark scripts: each smoke preset end to end, their logs, configuration, rl-zoo3 files."""

from __future__ import annotations

import csv
import importlib.util
import inspect
import json
import math
import os
import shutil
import subprocess
import sys
import warnings
from functools import cache
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT / "benchmarks"
SCRIPTS = {
    "exp1_td3_action_noise": {"arms": ("no_noise", "exploration_noise", "actuator_noise"), "front": False},
    "exp2_sac_reference": {"arms": ("with_reference", "without_reference"), "front": False},
    "exp3_sac_vs_capql_humanoid": {"arms": ("sac", "capql"), "front": True},
    "exp4_sac_vs_capql": {"arms": ("sac", "capql"), "front": True},
}
SMOKE_STEPS, SMOKE_CHUNK, SMOKE_SEEDS = 300, 150, (0, 1)
PNG = b"\x89PNG\r\n\x1a\n"


def run_script(name: str, *args: str, timeout: int = 600) -> subprocess.CompletedProcess:
    """Run a benchmark script in a fresh interpreter, as a user would."""
    env = {**os.environ, "MUJOCO_GL": "egl", "WANDB_SILENT": "true"}
    command = [sys.executable, str(BENCHMARKS / f"{name}.py"), *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)


def load_script(name: str):
    """Import a script as a module (the harness beside it on sys.path)."""
    if str(BENCHMARKS) not in sys.path:
        sys.path.insert(0, str(BENCHMARKS))
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


def rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as file:
        return list(csv.DictReader(file))


@cache
def smoke(name: str, root: Path) -> tuple[subprocess.CompletedProcess, Path]:
    """One smoke run per script, shared by the tests that read its outputs."""
    result = run_script(name, "--preset", "smoke", "--output-dir", str(root / name), "--workers", "2")
    folders = list((root / name).glob("*")) if (root / name).exists() else []
    return result, folders[0] if folders else root / name


def smoke_copy(name: str, root: Path, destination: Path) -> Path:
    """A copy of the script's smoke experiment folder under ``destination``, for a test that changes it."""
    _, original = smoke(name, root)
    folder = destination / original.name
    shutil.copytree(original, folder)
    return folder


@pytest.fixture(scope="module")
def smoke_root(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("smoke")


def run_dirs(folder: Path, arm: str) -> list[Path]:
    return sorted(d for d in (folder / "runs").iterdir() if f"-{arm}__" in d.name)


def final_window(episodes: list[dict[str, str]], steps: int, share: float) -> list[dict[str, str]]:
    """The complete episodes that ended in the last ``share`` of ``steps``."""
    return [e for e in episodes if e["end"] != "cut" and steps * (1 - share) < int(e["step"]) <= steps]


def final_window_mean(episodes: list[dict[str, str]], key: str, steps: int, share: float) -> float:
    values = [float(e[key]) for e in final_window(episodes, steps, share)]
    return float(np.mean(values)) if values else math.nan


@pytest.mark.parametrize("name", SCRIPTS)
def test_smoke_preset_runs_and_reports(name, smoke_root):
    """The smoke preset finishes, prints the summary table and leaves the experiment's files."""
    result, folder = smoke(name, smoke_root)
    assert result.returncode == 0, result.stderr[-3000:]
    for arm in SCRIPTS[name]["arms"]:
        assert f"| {arm} |" in result.stdout
    assert "wandb sync" in result.stdout
    expected = ["config.json", "metrics.json", "summary.md", "curves.png", "reward_terms.png"]
    expected += ["pareto.png"] if SCRIPTS[name]["front"] else []
    for filename in expected:
        assert (folder / filename).stat().st_size > 100, filename
    for filename in (f for f in expected if f.endswith(".png")):
        assert (folder / filename).read_bytes()[:8] == PNG
    assert (folder / "pareto.png").exists() == SCRIPTS[name]["front"]
    runs = sorted((folder / "runs").iterdir())
    assert len(runs) == len(SCRIPTS[name]["arms"]) * len(SMOKE_SEEDS)
    for run in runs:
        status = json.loads((run / "status.json").read_text())
        assert status == {"status": "finished", "steps": SMOKE_STEPS, "pid": status["pid"]} and status["pid"] > 0
        assert len(list((run / "wandb").glob("offline-run-*/*.wandb"))) == 1
        assert list((run / "tb").glob("events.out.tfevents.*"))


@pytest.mark.parametrize("name", SCRIPTS)
def test_smoke_episode_log_adds_up(name, smoke_root):
    """Episodes tile the step axis exactly, and each return is the sum of its reward terms."""
    _, folder = smoke(name, smoke_root)
    for run in sorted((folder / "runs").iterdir()):
        episodes = rows(run / "episodes.csv")
        assert episodes, run.name
        previous = 0
        for episode in episodes:
            assert int(episode["step"]) - previous == int(episode["length"])
            previous = int(episode["step"])
            terms = [float(v) for k, v in episode.items() if k.startswith("reward_")]
            assert float(episode["return"]) == pytest.approx(sum(terms), rel=1e-6, abs=1e-6)
        state = json.loads((run / "checkpoint" / "state.json").read_text())
        assert previous + state["recorder"]["episode"]["length"] == SMOKE_STEPS
        if name == "exp4_sac_vs_capql" and "-capql__" in run.name:
            for episode in episodes:  # bh-dyn-v0's reward is the unit-weight scalarization of the vector
                vector = sum(float(episode[f"objective_{i}"]) for i in range(3))
                assert vector == pytest.approx(float(episode["return"]), rel=1e-4, abs=1e-3)


@pytest.mark.parametrize("name", SCRIPTS)
def test_smoke_losses_are_logged_from_the_libraries(name, smoke_root):
    """Actor and critic losses every 100 steps once learning started, on one rising step counter."""
    _, folder = smoke(name, smoke_root)
    for run in sorted((folder / "runs").iterdir()):
        losses = rows(run / "losses.csv")
        steps = [int(r["step"]) for r in losses]
        assert steps == list(range(steps[0], SMOKE_STEPS + 1, 100)), run.name
        assert steps[0] <= 200  # learning starts at 64 (CAPQL) or 100 (SB3) in the smoke preset
        for row in losses:
            assert math.isfinite(float(row["critic_loss"])) and float(row["critic_loss"]) >= 0
        assert any(row["actor_loss"] for row in losses)


@pytest.mark.parametrize("name", SCRIPTS)
def test_smoke_metrics_match_the_logs(name, smoke_root):
    """metrics.json's final figures are those of the logged episodes in the final window, and it counts both
    the run's complete episodes and those the figures average."""
    _, folder = smoke(name, smoke_root)
    metrics = json.loads((folder / "metrics.json").read_text())
    assert metrics["complete"] is True
    assert metrics["steps_per_run"] == SMOKE_STEPS
    for arm in SCRIPTS[name]["arms"]:
        entry = metrics["arms"][arm]
        per_seed = []
        for run in run_dirs(folder, arm):
            episodes = rows(run / "episodes.csv")
            seed = run.name.split("__")[2]
            recorded = entry["seeds"][seed]
            assert recorded["episodes"] == sum(e["end"] != "cut" for e in episodes)
            assert recorded["final_episodes"] == len(final_window(episodes, SMOKE_STEPS, metrics["final_window"]))
            length = final_window_mean(episodes, "length", SMOKE_STEPS, metrics["final_window"])
            reward = final_window_mean(episodes, "return", SMOKE_STEPS, metrics["final_window"])
            if math.isnan(length):  # no episode ended in the window: no figure rather than a made-up one
                assert recorded["episode_length"] is None and recorded["episodic_reward"] is None
                continue
            assert recorded["episode_length"] == pytest.approx(length)
            assert recorded["episodic_reward"] == pytest.approx(reward)
            per_seed.append(reward)
        summary = entry["summary"]["episodic_reward"]
        assert summary["n"] == len(per_seed)
        if per_seed:
            assert summary["mean"] == pytest.approx(np.mean(per_seed))
            sample_std = np.std(per_seed, ddof=1) if len(per_seed) > 1 else None
            assert summary["std"] == pytest.approx(sample_std)


@pytest.mark.parametrize("name", [n for n, s in SCRIPTS.items() if s["front"]])
def test_smoke_fronts_share_axes(name, smoke_root):
    """CAPQL is evaluated over its weights, SAC at one point, at every chunk's end, hypervolume from the points."""
    from morl_baselines.common.performance_indicators import hypervolume

    _, folder = smoke(name, smoke_root)
    metrics = json.loads((folder / "metrics.json").read_text())
    ref_point = np.array(metrics["ref_point"])
    config = json.loads((folder / "config.json").read_text())["args"]
    for arm, points_per_eval in (("capql", config["front"]["n_weights"]), ("sac", 1)):
        for run in run_dirs(folder, arm):
            evals, fronts = rows(run / "evals.csv"), rows(run / "fronts.csv")
            assert [int(e["step"]) for e in evals] == list(range(SMOKE_CHUNK, SMOKE_STEPS + 1, SMOKE_CHUNK))
            for evaluation in evals:
                points = [p for p in fronts if p["step"] == evaluation["step"]]
                assert len(points) == int(evaluation["points"]) == points_per_eval
                front = [
                    [float(p[f"objective_{i}"]) for i in range(len(ref_point))] for p in points if p["on_front"] == "1"
                ]
                assert int(evaluation["cardinality"]) == len(front)
                assert float(evaluation["hypervolume"]) == pytest.approx(hypervolume(ref_point, front))
                if arm == "capql":
                    for p in points:
                        assert sum(float(p[f"weight_{i}"]) for i in range(len(ref_point))) == pytest.approx(1.0)


def test_smoke_metrics_front_is_the_last_evaluations_front(smoke_root):
    """metrics.json's front per seed is exactly the on-front points of that run's last evaluation."""
    _, folder = smoke("exp4_sac_vs_capql", smoke_root)
    metrics = json.loads((folder / "metrics.json").read_text())
    for arm in ("capql", "sac"):
        for run in run_dirs(folder, arm):
            fronts = rows(run / "fronts.csv")
            last = fronts[-1]["step"]
            expected = [
                [float(p[f"objective_{i}"]) for i in range(3)]
                for p in fronts
                if p["step"] == last and p["on_front"] == "1"
            ]
            recorded = metrics["arms"][arm]["seeds"][run.name.split("__")[2]]["front"]
            np.testing.assert_allclose(recorded, expected)
            assert len(recorded) == int(rows(run / "evals.csv")[-1]["cardinality"])


def test_default_reference_point_is_the_objective_floors_times_the_episode_cap():
    """(-10500, -15000, -500) for a 1000-step cap, as benchmarks/README.md gives it; (-525, -750, -25) for 50;
    only for the default reward weights."""
    load_script("exp4_sac_vs_capql")  # puts the harness on sys.path
    from harness.config import FrontConfig
    from harness.pareto import resolve_front

    for cap, expected in ((1000, (-10500.0, -15000.0, -500.0)), (50, (-525.0, -750.0, -25.0))):
        spec = resolve_front(FrontConfig(max_episode_steps=cap, n_weights=3, eu_weights=3), "mo-bh-dyn-v0", 3)
        assert spec.ref_point == pytest.approx(expected)
    # Keywords that leave the reward's scale as it is keep the default; one that rescales it needs a given point.
    config = FrontConfig(max_episode_steps=50, n_weights=3, eu_weights=3)
    same = {"forward_reward_weight": 10.0, "use_reference": False, "include_cinert_in_observation": False}
    assert resolve_front(config, "mo-bh-dyn-v0", 3, same).ref_point == pytest.approx((-525.0, -750.0, -25.0))
    for env_id in ("mo-bh-dyn-v0", "mo-humanoid-lipm-v0"):
        with pytest.raises(ValueError, match=f"{env_id}'s default reward weights, and env_kwargs sets ctrl_cost"):
            resolve_front(config, env_id, 3, {"ctrl_cost_weight": 1.0})
    given = FrontConfig(max_episode_steps=50, n_weights=3, eu_weights=3, ref_point=(-1e4, -1e4, -1e4))
    assert resolve_front(given, "mo-bh-dyn-v0", 3, {"ctrl_cost_weight": 1.0}).ref_point == (-1e4, -1e4, -1e4)


def test_front_indicators_leave_dominated_points_out():
    """Hypervolume, expected utility and cardinality count the non-dominated points only."""
    import mo_gymnasium as mo_gym

    load_script("exp4_sac_vs_capql")
    from harness.pareto import FrontEvaluator
    from harness.spec import FrontSpec

    spec = FrontSpec(((1.0, 0.0), (0.0, 1.0)), 1, 10, ((1.0, 0.0), (0.5, 0.5), (0.0, 1.0)), (0.0, 0.0), ("a", "b"))
    evaluator = FrontEvaluator(spec, lambda: mo_gym.make("mo-mountaincarcontinuous-v0"), seed=0)
    points = [((1.0, 0.0), np.array([3.0, 1.0])), ((0.0, 1.0), np.array([1.0, 3.0])), (None, np.array([1.0, 1.0]))]
    result = evaluator._indicators(points, seconds=0.0)
    assert [p.on_front for p in result.points] == [True, True, False]
    assert result.cardinality == 2
    assert result.hypervolume == pytest.approx(3 * 1 + 1 * 3 - 1 * 1)  # the union of the two boxes from (0, 0)
    assert result.expected_utility == pytest.approx((3 + 2 + 3) / 3)  # best of the two per weight, averaged


def test_points_below_the_reference_point_are_warned_about_once():
    """Front points that do not dominate the reference point add no hypervolume: the evaluator warns once per
    run, as a given front.ref_point above the returns made every hypervolume 0 without a word."""
    import mo_gymnasium as mo_gym

    load_script("exp4_sac_vs_capql")
    from harness.pareto import FrontEvaluator
    from harness.spec import FrontSpec

    def evaluator(ref_point):
        spec = FrontSpec(((1.0, 0.0),), 1, 10, ((1.0, 0.0), (0.0, 1.0)), ref_point, ("a", "b"))
        return FrontEvaluator(spec, lambda: mo_gym.make("mo-mountaincarcontinuous-v0"), seed=0)

    points = [((1.0, 0.0), np.array([3.0, 1.0])), ((0.0, 1.0), np.array([1.0, 3.0]))]
    above, below = evaluator((2.0, 0.0)), evaluator((0.0, 0.0))
    with pytest.warns(UserWarning, match=r"front points \[\[1.0, 3.0\]\] do not dominate the reference point"):
        assert above._indicators(points, seconds=0.0).hypervolume == pytest.approx(1.0)  # (3, 1)'s box alone
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        above._indicators(points, seconds=0.0)  # once per run
        below._indicators(points, seconds=0.0)  # every point above it: no warning


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_returns_are_refused_with_their_weights(bad):
    """A NaN return was dropped by the Pareto filter without a word, and an infinite one made the hypervolume
    inf and the expected utility NaN: the evaluator names the policy whose returns are not finite."""
    import mo_gymnasium as mo_gym

    load_script("exp4_sac_vs_capql")
    from harness.pareto import FrontEvaluator
    from harness.spec import FrontSpec

    spec = FrontSpec(((1.0, 0.0), (0.0, 1.0)), 1, 10, ((1.0, 0.0), (0.0, 1.0)), (-1.0, -1.0), ("a", "b"))
    evaluator = FrontEvaluator(spec, lambda: mo_gym.make("mo-mountaincarcontinuous-v0"), seed=0)
    points = [((1.0, 0.0), np.array([1.0, 1.0])), ((0.0, 1.0), np.array([bad, 5.0]))]
    with pytest.raises(ValueError, match=r"non-finite vector returns \(weights \[0.0, 1.0\]: \[-?(nan|inf), 5.0\]\)"):
        evaluator._indicators(points, seconds=0.0)


@pytest.mark.parametrize("added", [3, 7])  # a buffer not yet full, and one that wrapped round
def test_grown_replay_buffers_keep_every_transition_in_order(added):
    """On a resume with more chunks the checkpoint's buffers get the new cap and keep what they held, oldest first."""
    load_script("exp4_sac_vs_capql")
    from gymnasium.spaces import Box
    from harness.trainers import grow_capql_memory, grow_sb3_buffer
    from morl_baselines.multi_policy.capql.capql import ReplayMemory
    from stable_baselines3.common.buffers import ReplayBuffer

    space = Box(-np.inf, np.inf, (2,))
    buffer, memory = ReplayBuffer(5, space, Box(-1, 1, (1,)), device="cpu"), ReplayMemory(5)
    for k in range(added):
        obs = np.full((1, 2), float(k))
        buffer.add(obs, obs + 0.5, np.zeros((1, 1)), np.array([k]), np.array([False]), [{}])
        memory.push(obs[0], [0.0], [1.0], [k], obs[0] + 0.5, False)
    grow_sb3_buffer(buffer, 12)
    grow_capql_memory(memory, 12)
    kept = list(range(max(0, added - 5), added))  # the five latest, or all
    assert buffer.buffer_size == memory.capacity == 12 and buffer.pos == len(memory) == len(kept)
    assert not buffer.full  # else sampling would draw the empty rows
    assert set(buffer.sample(64).observations[:, 0].tolist()) <= set(map(float, kept))
    np.testing.assert_array_equal(buffer.observations[: len(kept), 0, 0], kept)
    np.testing.assert_array_equal(buffer.next_observations[: len(kept), 0, 0], np.add(kept, 0.5))
    np.testing.assert_array_equal(buffer.rewards[: len(kept), 0], kept)
    assert [float(t[0][0]) for t in memory.buffer] == kept
    buffer.add(np.full((1, 2), 99.0), np.zeros((1, 2)), np.zeros((1, 1)), np.array([99]), np.array([False]), [{}])
    memory.push(np.full(2, 99.0), [0.0], [1.0], [99], np.zeros(2), False)
    assert buffer.observations[len(kept), 0, 0] == 99 and memory.buffer[len(kept)][0][0] == 99  # appended after


def smoke_capql_arm(tmp_path: Path):
    """Exp. 4's smoke-preset CAPQL arm and an env of it."""
    module = load_script("exp4_sac_vs_capql")
    from harness.config import parse
    from harness.envs import make_env

    args = parse(module.Args, module.PRESETS, ["--preset", "smoke", "--seeds", "0", "--arms", "capql"])
    arm = module.build(args, tmp_path / "experiment", 1).arm("capql")
    return arm, make_env(arm)


def test_capql_resumed_with_more_chunks_gets_the_larger_memory(tmp_path):
    """CAPQL's checkpoint, loaded into a run of three times the budget, keeps its transitions and the new cap."""
    (arm, env), ref_point = smoke_capql_arm(tmp_path), np.zeros(3)
    from harness.trainers import CAPQLTrainer  # the harness is importable once a script is loaded

    small = CAPQLTrainer(arm, env, 0, lambda *_: None, 150, ref_point)
    for k in range(3):
        small.model.replay_buffer.push(np.full(2, k), [0.0], [1.0], [k], np.zeros(2), False)
    state = small.save(tmp_path)
    large = CAPQLTrainer(arm, env, 0, lambda *_: None, 450, ref_point)
    large.load(tmp_path, state, seed=1)
    memory = large.model.replay_buffer
    assert memory.capacity == 450 and [int(t[0][0]) for t in memory.buffer] == [0, 1, 2]
    env.close()


def test_capql_checkpoints_of_the_earlier_layout_resume(tmp_path):
    """A checkpoint from before the replay memory had a file of its own (inside capql.tar, as CAPQL.save keeps
    it by default) resumes with its transitions; one with neither is refused by name, where CAPQL's load kept
    an empty memory."""
    arm, env = smoke_capql_arm(tmp_path)
    from harness.trainers import CAPQLTrainer

    earlier = CAPQLTrainer(arm, env, 0, lambda *_: None, 150, np.zeros(3))
    for k in range(3):
        earlier.model.replay_buffer.push(np.full(2, k), [0.0], [1.0], [k], np.zeros(2), False)
    earlier.model.save(save_dir=str(tmp_path), filename="capql", save_replay_buffer=True)
    state = {"global_step": 3, "num_episodes": 0}
    resumed = CAPQLTrainer(arm, env, 0, lambda *_: None, 150, np.zeros(3))
    resumed.load(tmp_path, state, seed=1)
    assert [int(t[0][0]) for t in resumed.model.replay_buffer.buffer] == [0, 1, 2]
    earlier.model.save(save_dir=str(tmp_path), filename="capql", save_replay_buffer=False)
    with pytest.raises(FileNotFoundError, match="holds CAPQL's networks but no replay memory"):
        CAPQLTrainer(arm, env, 0, lambda *_: None, 150, np.zeros(3)).load(tmp_path, state, seed=1)
    env.close()


def test_smoke_tensorboard_has_the_panels(smoke_root):
    """TensorBoard holds the four panels and the reward terms, one event per logged row."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    _, folder = smoke("exp4_sac_vs_capql", smoke_root)
    for run in sorted((folder / "runs").iterdir()):
        accumulator = EventAccumulator(str(run / "tb"))
        accumulator.Reload()
        tags = set(accumulator.Tags()["scalars"])
        assert {"charts/avg_episodic_length", "charts/avg_episodic_return", "losses/actor_loss"} <= tags
        assert {"losses/critic_loss", "rewards/forward", "rewards/robustness", "rewards/efficiency"} <= tags
        complete = [int(e["step"]) for e in rows(run / "episodes.csv") if e["end"] != "cut"]
        assert [event.step for event in accumulator.Scalars("charts/episodic_length")] == complete


def test_runs_are_identical_on_one_or_two_workers(smoke_root, tmp_path):
    """Runs one after the other on one worker write the same logs as beside others on two, each in a process of
    its own (in a reused process only the first run paid the first-use costs counted in its wall time)."""
    _, folder = smoke("exp2_sac_reference", smoke_root)
    result = run_script(
        "exp2_sac_reference", "--preset", "smoke", "--output-dir", str(tmp_path), "--workers", "1",
        "--arms", "without_reference", "--seeds", "0", "1",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    alone = run_dirs(next(tmp_path.iterdir()), "without_reference")
    together = run_dirs(folder, "without_reference")
    assert [d.name.split("__")[2] for d in alone] == [d.name.split("__")[2] for d in together] == ["0", "1"]
    for one, two in zip(alone, together, strict=True):
        for filename in ("episodes.csv", "losses.csv"):
            assert (one / filename).read_bytes() == (two / filename).read_bytes()
    first, second = (json.loads((run / "status.json").read_text())["pid"] for run in alone)
    assert first != second


def test_ray_backend_writes_the_same_logs(smoke_root, tmp_path):
    """The grid on a local Ray cluster writes the same logs as on local worker processes."""
    pytest.importorskip("ray")
    _, folder = smoke("exp2_sac_reference", smoke_root)
    result = run_script(
        "exp2_sac_reference", "--preset", "smoke", "--output-dir", str(tmp_path), "--backend", "ray",
        "--workers", "1", "--arms", "with_reference", "--seeds", "0", "1",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    on_ray = run_dirs(next(tmp_path.iterdir()), "with_reference")
    for ray_run, local in zip(on_ray, run_dirs(folder, "with_reference"), strict=True):
        for filename in ("episodes.csv", "losses.csv"):
            assert (ray_run / filename).read_bytes() == (local / filename).read_bytes()
    first, second = (json.loads((run / "status.json").read_text())["pid"] for run in on_ray)
    assert first != second  # a fresh Ray worker for each run, as a local process


def test_robustness_evaluation_keeps_its_own_limit_and_termination():
    """An arm trained without termination or with another episode limit is evaluated with falls ending episodes."""
    load_script("exp2_sac_reference")  # puts the harness on sys.path
    from harness.robustness import RobustnessEvaluation
    from harness.spec import ArmSpec, TrainedPolicy

    kwargs = {"terminate_when_unhealthy": False, "max_episode_steps": 50, "use_reference": False}
    arm = ArmSpec("sac", "SAC", "sac", "bh-dyn-v0", {}, env_kwargs=kwargs)
    zero = TrainedPolicy(arm, seed=0, steps=0, model=lambda obs: np.zeros(14, dtype=np.float32), weights=None)
    figures = RobustnessEvaluation(conditions=("nominal",), episodes=1, max_steps=200)(zero)
    assert figures["nominal_survival"] == 0.0  # zero torque falls, and the fall ends the episode


@pytest.mark.parametrize("name", ["exp2_sac_reference", "exp4_sac_vs_capql"])
def test_smoke_final_policies_are_evaluated_for_robustness(name, smoke_root):
    """Exp. 2 and 4 measure each final policy under perturbations: per-run report, metrics, plot."""
    _, folder = smoke(name, smoke_root)
    metrics = json.loads((folder / "metrics.json").read_text())
    for arm in SCRIPTS[name]["arms"]:
        for seed in SMOKE_SEEDS:
            run = next((folder / "runs").glob(f"*-{arm}__{seed}__*"))
            report = json.loads((run / "robustness.json").read_text())
            assert set(report["conditions"]) == {"nominal", "push_0.6"}  # the smoke preset's
            nominal = report["conditions"]["nominal"]["summary"]
            final = json.loads((run / "final.json").read_text())["robustness"]
            assert final["nominal_survival"] == nominal["survival_rate"]
            assert final["nominal_speed"] == pytest.approx(nominal["speed"])
            assert final["nominal_cot_episodes"] == nominal["cost_of_transport_episodes"]  # what nominal_cot averages
            assert final["worst_survival"] == report["conditions"]["push_0.6"]["summary"]["survival_rate"]
            assert (run / "robustness.png").read_bytes().startswith(PNG)
            timing = json.loads((run / "timing.json").read_text())
            spent = timing["train_seconds"] + timing["eval_seconds"] + timing["final_eval_seconds"]
            assert timing["final_eval_seconds"] > 0 and timing["wall_seconds"] > spent  # the final evaluation counts
        summary = metrics["arms"][arm]["summary"]["final"]
        assert summary["robustness.nominal_survival"]["n"] == len(SMOKE_SEEDS)
    assert (folder / "robustness.png").read_bytes().startswith(PNG)
    table = (folder / "summary.md").read_text()
    assert "robustness.perturbed_survival" in table
    # The caption says where each column comes from: not all of them average the run's last 10%.
    caption = table.splitlines()[0]
    assert "episodes and losses over the last 10% of each run" in caption
    assert "robustness.* of the final policy" in caption
    assert ("the front's figures at the last evaluation" in caption) == (name == "exp4_sac_vs_capql")


def test_evaluation_command_reproduces_a_runs_robustness_report(smoke_root, tmp_path):
    """`python -m bh_dyn_env.evaluation` given a finished Exp. 4 run's checkpoint, SAC's model or CAPQL's with
    the equal weights the run evaluates it with (1 1 1, scaled to a third each), writes the run's own robustness
    report but for the policy's name: a user's re-evaluation measures the same policy. CAPQL's checkpoint holds
    tensors only, its replay memory being a file of its own."""
    import torch

    from bh_dyn_env.evaluation import main as evaluation_main

    _, folder = smoke("exp4_sac_vs_capql", smoke_root)
    for arm, policy, options in (
        ("sac", "model.zip", ["--algo", "sac"]),
        ("capql", "capql.tar", ["--algo", "capql", "--weights", "1", "1", "1"]),
    ):
        run = next((folder / "runs").glob(f"*-{arm}__0__*"))
        report = json.loads((run / "robustness.json").read_text())
        assert report["seeds"] == list(range(len(report["seeds"])))  # the command's seeds, 0..N-1
        out = tmp_path / arm
        evaluation_main(["--policy", str(run / "checkpoint" / policy), *options, "--env", report["env_id"],
                         "--seeds", str(len(report["seeds"])), "--max-steps", str(report["max_steps"]),
                         "--conditions", *report["conditions"], "--out", str(out)])  # fmt: skip
        again = json.loads((out / "robustness.json").read_text())
        name = arm.upper()
        assert (again.pop("policy"), report.pop("policy")) == (name, f"{name} on {report['env_id']}, seed 0")
        assert again == report
    checkpoint = torch.load(run / "checkpoint" / "capql.tar", weights_only=True)  # refuses any pickled object
    assert "replay_buffer" not in checkpoint and (run / "checkpoint" / "replay_buffer.pkl").stat().st_size > 0


def test_summary_cells_say_how_many_seeds_have_a_figure():
    """A table cell averaged over fewer seeds than the experiment ran says how many; none gives n/a."""
    load_script("exp2_sac_reference")  # puts the harness on sys.path
    from harness.report import _cell

    assert _cell({"mean": 47.0, "std": None, "n": 1}, seeds=2) == "47 (1 of 2 seeds)"
    assert _cell({"mean": 40.0, "std": 2.0, "n": 2}, seeds=2) == "40 ± 2"
    assert _cell({"mean": 40.0, "std": None, "n": 1}, seeds=1) == "40"
    assert _cell({"mean": None, "std": None, "n": 0}, seeds=2) == "n/a"


def test_counts_in_titles_are_singular_for_one():
    """count, which the summary's title and the start-up line use, says "1 seed", not "1 seeds"."""
    load_script("exp2_sac_reference")
    from harness.report import count

    assert [count(n, "seed") for n in (0, 1, 2)] == ["0 seeds", "1 seed", "2 seeds"]


def test_resume_refuses_another_scripts_experiment(smoke_root, tmp_path):
    """Exp. 4's script does not resume (or rewrite the report of) an Exp. 2 folder: it names the folder's script."""
    exp2_folder = smoke_copy("exp2_sac_reference", smoke_root, tmp_path)  # a regression must not touch the shared one
    before = (exp2_folder / "metrics.json").read_bytes()
    result = run_script("exp4_sac_vs_capql", "--resume", str(exp2_folder))
    assert result.returncode == 2
    assert "an experiment of exp2_sac_reference.py, not of exp4_sac_vs_capql.py" in result.stderr
    assert (exp2_folder / "metrics.json").read_bytes() == before


@pytest.mark.parametrize(("text", "message"), [("{nope", "is not valid JSON"), ('{"args": {}}', "no script, stamp")])
def test_resume_names_a_broken_configuration(tmp_path, capsys, text, message):
    """A config.json that is not JSON, or not an experiment's, is named with its path (a KeyError traceback before)."""
    module = load_script("exp4_sac_vs_capql")
    from harness.cli import main

    (tmp_path / "config.json").write_text(text)
    assert main(module.Args, module.PRESETS, module.build, ["--resume", str(tmp_path)]) == 2
    error = capsys.readouterr().err
    assert str(tmp_path / "config.json") in error and message in error


def test_resume_with_more_chunks_is_remembered(smoke_root, tmp_path):
    """Chunks added on --resume are saved: a later plain --resume reports the extended runs, not the first budget."""
    folder = smoke_copy("exp1_td3_action_noise", smoke_root, tmp_path)
    extended = run_script("exp1_td3_action_noise", "--resume", str(folder), "--budget.chunks", "3", "--workers", "2")
    assert extended.returncode == 0, extended.stderr[-3000:]
    assert json.loads((folder / "config.json").read_text())["args"]["budget"]["chunks"] == 3
    metrics = json.loads((folder / "metrics.json").read_text())
    assert metrics["steps_per_run"] == 3 * SMOKE_CHUNK
    from stable_baselines3.common.save_util import load_from_pkl

    for run in (folder / "runs").iterdir():  # the buffers grew with the budget: no transition was dropped
        buffer = load_from_pkl(run / "checkpoint" / "replay_buffer.pkl")
        assert buffer.buffer_size == 3 * SMOKE_CHUNK and buffer.full, run.name
    again = run_script("exp1_td3_action_noise", "--resume", str(folder))
    assert again.returncode == 0, again.stderr[-3000:]
    assert json.loads((folder / "metrics.json").read_text())["steps_per_run"] == 3 * SMOKE_CHUNK


def test_an_experiment_in_use_is_not_resumed_twice(smoke_root, tmp_path, capsys):
    """A --resume of a folder another live process runs is refused; once that process is gone, however, it resumes."""
    module = load_script("exp2_sac_reference")
    from harness.cli import LOCK_FILE, main

    folder = smoke_copy("exp2_sac_reference", smoke_root, tmp_path)
    holder = (  # another process running the experiment: it holds the lock, as the script does
        "import fcntl, sys, time\n"
        f"lock = open({str(folder / LOCK_FILE)!r}, 'a+')\n"
        "fcntl.flock(lock, fcntl.LOCK_EX)\n"
        "lock.truncate(0); lock.write('4242'); lock.flush()\n"
        "print('locked', flush=True)\n"
        "time.sleep(60)\n"
    )
    other = subprocess.Popen([sys.executable, "-c", holder], stdout=subprocess.PIPE, text=True)
    try:
        assert other.stdout.readline().strip() == "locked"
        assert main(module.Args, module.PRESETS, module.build, ["--resume", str(folder)]) == 2
        assert "is in use by process 4242" in capsys.readouterr().err
    finally:
        other.kill()  # as a SIGKILL would end a run: the system releases its lock
        other.wait()
    assert main(module.Args, module.PRESETS, module.build, ["--resume", str(folder), "--no-progress"]) == 0
    assert (folder / LOCK_FILE).read_text() == f"{os.getpid()}\n"  # the last holder, named alone


def test_report_without_an_arms_timing(smoke_root, tmp_path):
    """An arm none of whose runs wrote timing.json (none started, or all failed early) still gets a report."""
    folder = smoke_copy("exp2_sac_reference", smoke_root, tmp_path)
    for run in run_dirs(folder, "without_reference"):
        (run / "timing.json").unlink()
    result = run_script("exp2_sac_reference", "--resume", str(folder))
    assert result.returncode == 0, result.stderr[-3000:]
    row = next(line for line in (folder / "summary.md").read_text().splitlines() if line.startswith("| without_"))
    assert row.rstrip(" |").endswith("n/a")  # the wall-time column, which comes last


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--capql.learning-starts", "10", "--capql.batch-size", "32"], "capql.learning_starts (10) must be at least"),
        (["--seeds", "1", "1"], "seeds must be distinct"),
        (["--arms", "sac", "sac"], "arms must name distinct arms"),
        (["--env-kwargs", "{not json"], "env_kwargs is not valid JSON"),
        # Blamed on the robustness evaluation before, with --robustness.no-enabled as the fix.
        (["--env-kwargs", '{"no_such_option": 1}'], "cannot make 'bh-dyn-v0' with env_kwargs {'no_such_option': 1}"),
        (["--env-id", "nonexistent-v0"], "cannot make 'nonexistent-v0' with env_kwargs {}: Environment `nonexistent`"),
        (["--mo-env-id", "nonexistent-v0"], "cannot make 'nonexistent-v0' with env_kwargs {}: Environment"),
        (["--env-id", "nonexistent-v0", "--robustness.no-enabled"], "cannot make 'nonexistent-v0' with env_kwargs {}"),
        (["--front.weights", "0.5,0.5"], "front.weights: '0.5,0.5' has 2 values"),
        (["--front.n-weights", "100", "--front.episodes", "5"], "more than front.max_cost"),
        (["--mo-env-id", "mo-humanoid-v4", "--robustness.no-enabled"], "cannot be evaluated on the vector objectives"),
        (["--sac.ent-coef", "often"], "sac.ent_coef must be"),
        (["--sac.ent-coef", "auto_inf"], "sac.ent_coef must be"),  # trained into NaN
        (["--sac.ent-coef", "-1"], "sac.ent_coef must be"),
        (["--front.n-weights", "2"], "front.n_weights (2) must be at least the number of objectives (3)"),
        (["--front.eu-weights", "1"], "front.eu_weights"),
        # Found after the whole training budget before: the robustness evaluation reads bh_dyn_env's info.
        (["--env-id", "Humanoid-v5", "--mo-env-id", "mo-humanoid-v5", "--front.ref-point", "0", "0"], "robustness"),
        (["--env-kwargs", '{"xml_file": "scene.xml"}', "--robustness.conditions", "rough_0.03"], "sets xml_file"),
        # Checked against --env-id alone before: CAPQL alone trained on mo-humanoid-v4, then its evaluation failed.
        (["--arms", "capql", "--mo-env-id", "mo-humanoid-v4"], "robustness: 'mo-humanoid-v4' is not an environment of"),
        (
            ["--arms", "capql", "--mo-env-id", "mo-humanoid-lipm-v0", "--robustness.conditions", "rough_0.03"],
            "robustness.conditions: rough_0.03 not available for mo-humanoid-lipm-v0",
        ),
        (["--budget.chunks", "0"], "budget.chunks must be a positive integer"),
        (["--resume", "/nonexistent/experiment"], "no experiment there"),
        (["--robustness.conditions", "earthquake"], "robustness.conditions: earthquake not available"),
        (["--robustness.episodes", "0"], "robustness.episodes must be a positive integer"),
        # Accepted before: a run that never trains, a scalar learner on a vector reward, late failures.
        (["--budget.chunks", "1", "--sac.learning-starts", "150"], "sac.learning_starts (150) is not below the run's"),
        # Accepted before, and the run failed after its first chunk: SB3's last rollout overran the chunk's end.
        (["--sac.train-freq", "4"], "sac.train_freq (4) does not divide budget.chunk_steps (150)"),
        # Accepted before: the evaluation after the only chunk was costed as if 1000 chunks came first.
        (
            ["--budget.chunks", "1", "--budget.eval-every", "1000", "--front.max-episode-steps", "1000"],
            "every 150 training steps on average",
        ),
        (["--env-id", "mo-bh-dyn-v0"], "'mo-bh-dyn-v0' is multi-objective"),
        (["--seeds", "4294967296"], "seeds must be at most 2,147,483,647"),
        (["--ray-address", "127.0.0.1:1"], "ray_address is for --backend ray"),
        # Accepted before: front points below the default floors add no hypervolume; a point counted twice.
        (["--env-kwargs", '{"robustness_reward_weight": 200}'], "front.ref_point is needed: the default reference"),
        (["--front.weights", "0.5,0.5,0", "0.5,0.5,0.0"], "front.weights: '0.5,0.5,0.0' is given twice"),
        # Accepted before, and every run failed: at CAPQL's first update, at W&B's start.
        (["--capql.buffer-size", "16"], "capql.buffer_size (16) must be at least capql.batch_size (32)"),
        (["--wandb-project-name", "a/b"], "wandb_project_name: Invalid project name 'a/b'"),
        (["--wandb-project-name", ""], "wandb_project_name must not be empty"),
        # pymoo's "argmax of an empty sequence" before, or minutes of generating weights.
        (["--front.eu-weights", "20000"], "front.eu_weights (20000) must be at most 500"),
        (["--front.n-weights", "501", "--front.max-cost", "1e9"], "front.n_weights (501) must be at most 500"),
    ],
)
def test_bad_options_are_named(arguments, message, capsys, tmp_path):
    """A bad option ends with status 2 and a message that names it, before any run starts."""
    module = load_script("exp4_sac_vs_capql")
    from harness.cli import main

    status = main(
        module.Args, module.PRESETS, module.build, ["--preset", "smoke", "--output-dir", str(tmp_path), *arguments]
    )
    assert status == 2
    assert message in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("chunks, eval_every", [(40, 1), (3, 2), (13, 4), (1, 1000), (8, 8), (9, 2)])
def test_the_front_cost_counts_every_evaluation_of_a_run(chunks, eval_every):
    """The cost check's training steps per evaluation are the run's steps over the chunks it evaluates after,
    every eval_every-th and the last: costed as eval_every chunks apart, one evaluation after a single chunk
    passed for a thousandth of its cost."""
    load_script("exp4_sac_vs_capql")
    from harness.cli import steps_between_evaluations
    from harness.config import Budget

    evaluated = [c for c in range(1, chunks + 1) if c % eval_every == 0 or c == chunks]
    budget = Budget(chunks=chunks, chunk_steps=150, eval_every=eval_every)
    assert steps_between_evaluations(budget) == pytest.approx(chunks * 150 / len(evaluated))


def test_exp2_names_a_bad_env_keyword_as_the_envs(capsys, tmp_path):
    """Exp. 2 checks its env before the robustness evaluation, as Exp. 4 does: the evaluation took the env's error
    for its own, and named --robustness.no-enabled as the fix."""
    module = load_script("exp2_sac_reference")
    from harness.cli import main

    arguments = ["--preset", "smoke", "--output-dir", str(tmp_path), "--env-kwargs", '{"no_such_option": 1}']
    assert main(module.Args, module.PRESETS, module.build, arguments) == 2
    error = capsys.readouterr().err
    assert "cannot make 'bh-dyn-v0' with env_kwargs {'no_such_option': 1}" in error and "robustness" not in error


def test_default_reference_point_holds_for_the_weights_outside_the_objectives():
    """mo-humanoid-v4's vector reads neither forward_reward_weight nor the biped's weights: changing one keeps the
    default reference point (Exp. 3 refused it); what enters the vector, or keeps the healthy reward paid after a
    fall, still needs a front.ref_point."""
    load_script("exp3_sac_vs_capql_humanoid")
    from harness.config import FrontConfig
    from harness.pareto import KNOWN_OBJECTIVES, REWARD_SCALES, resolve_front

    assert REWARD_SCALES.keys() == KNOWN_OBJECTIVES.keys()
    config = FrontConfig(n_weights=3, eu_weights=3)
    default = resolve_front(config, "mo-humanoid-v4", 2).ref_point
    assert resolve_front(config, "mo-humanoid-v4", 2, {"forward_reward_weight": 3.0}).ref_point == default
    for key, value in (("ctrl_cost_weight", 1.0), ("healthy_reward", 1.0), ("terminate_when_unhealthy", False)):
        with pytest.raises(ValueError, match=f"front.ref_point is needed: .* env_kwargs sets {key}"):
            resolve_front(config, "mo-humanoid-v4", 2, {key: value})
    with pytest.raises(ValueError, match="env_kwargs sets forward_reward_weight"):  # the biped's vector reads it
        resolve_front(config, "mo-bh-dyn-v0", 3, {"forward_reward_weight": 3.0})


def test_online_wandb_without_credentials_is_refused_up_front(capsys, tmp_path, monkeypatch):
    """--wandb-mode online without a W&B key is named before the folder is made (every run failed after it)."""
    module = load_script("exp4_sac_vs_capql")
    from harness.cli import main

    monkeypatch.delenv("WANDB_API_KEY", raising=False)
    monkeypatch.delenv("NETRC", raising=False)  # W&B reads a key from the netrc it names
    monkeypatch.setenv("HOME", str(tmp_path / "home"))  # no ~/.netrc
    monkeypatch.setenv("WANDB_CONFIG_DIR", str(tmp_path / "wandb-config"))
    runs = tmp_path / "runs"
    arguments = ["--preset", "smoke", "--output-dir", str(runs), "--wandb-mode", "online"]
    assert main(module.Args, module.PRESETS, module.build, arguments) == 2
    assert "wandb_mode online needs W&B credentials" in capsys.readouterr().err
    monkeypatch.setenv("WANDB_API_KEY", "short")  # W&B's own AuthenticationError, a traceback before
    assert main(module.Args, module.PRESETS, module.build, arguments) == 2
    assert "W&B refuses the credentials it finds" in capsys.readouterr().err
    assert not runs.exists()


def test_option_checks_accept_their_bounds(smoke_root, tmp_path):
    """The largest seed is accepted, and a resume may run a Ray experiment's folder on local workers."""
    module = load_script("exp2_sac_reference")
    from harness.config import parse

    parse(module.Args, module.PRESETS, ["--preset", "smoke", "--seeds", str(2**31 - 1)]).check()
    folder = smoke_copy("exp2_sac_reference", smoke_root, tmp_path)
    config = json.loads((folder / "config.json").read_text())
    config["args"] |= {"backend": "ray", "ray_address": "127.0.0.1:6379"}
    (folder / "config.json").write_text(json.dumps(config))
    resumed = parse(module.Args, module.PRESETS, ["--resume", str(folder), "--backend", "local"])
    resumed.check()
    assert (resumed.backend, resumed.ray_address) == ("local", "127.0.0.1:6379")


def test_a_ray_address_where_nothing_answers_is_named(capsys, tmp_path):
    """--ray-address of a port nobody listens on is refused up front; Ray itself retried without end."""
    import socket

    module = load_script("exp2_sac_reference")
    from harness.cli import main

    with socket.socket() as probe:  # a port that was free a moment ago
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    for address, message in ((f"127.0.0.1:{port}", "no Ray cluster answers there"), ("cluster", "must be host:port")):
        arguments = ["--preset", "smoke", "--output-dir", str(tmp_path), "--backend", "ray", "--ray-address", address]
        assert main(module.Args, module.PRESETS, module.build, arguments) == 2
        assert message in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_an_output_dir_under_a_file_is_named(capsys, tmp_path):
    """An --output-dir that is a file, or lies under one, is refused before anything is written."""
    module = load_script("exp4_sac_vs_capql")
    from harness.cli import main

    (tmp_path / "afile").write_text("")
    for output_dir in (tmp_path / "afile", tmp_path / "afile" / "sub"):
        status = main(module.Args, module.PRESETS, module.build, ["--preset", "smoke", "--output-dir", str(output_dir)])
        assert status == 2
        assert f"{str(tmp_path / 'afile')!r} is a file" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["afile"]


def test_an_output_dir_that_cannot_be_made_is_named(capsys, tmp_path, monkeypatch):
    """A folder the system refuses to make (no permission, a read-only disk) ends with the scripts' error line
    and status 2, not a traceback."""
    module = load_script("exp4_sac_vs_capql")
    from harness.cli import main

    def refuse(self, *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "mkdir", refuse)
    status = main(module.Args, module.PRESETS, module.build, ["--preset", "smoke", "--output-dir", str(tmp_path)])
    assert status == 2
    assert f"output_dir {str(tmp_path)!r}: the experiment's folder cannot be made" in capsys.readouterr().err


def test_resume_may_change_how_runs_report(smoke_root, tmp_path):
    """The W&B options are the resumed runs' to change, like the workers: a W&B run gets its kept history again.
    A project name W&B refuses was saved, failed every run, and could not be changed on resume. Later plain
    resumes keep what a resume gave, as they keep its chunks."""
    folder = smoke_copy("exp4_sac_vs_capql", smoke_root, tmp_path)
    module = load_script("exp4_sac_vs_capql")
    from harness.cli import main
    from harness.config import parse

    changes = ["--wandb-mode", "disabled", "--wandb-project-name", "renamed", "--wandb-entity", "team"]
    assert main(module.Args, module.PRESETS, module.build, ["--resume", str(folder), *changes, "--no-progress"]) == 0
    later = parse(module.Args, module.PRESETS, ["--resume", str(folder)])
    later.check()
    assert (later.wandb_mode, later.wandb_project_name, later.wandb_entity) == ("disabled", "renamed", "team")


def test_resume_refuses_a_changed_configuration(smoke_root, tmp_path, capsys):
    """--resume continues the saved configuration and names the options that would change it."""
    folder = smoke_copy("exp4_sac_vs_capql", smoke_root, tmp_path)  # a regression must not touch the shared one
    module = load_script("exp4_sac_vs_capql")
    from harness.cli import main

    status = main(module.Args, module.PRESETS, module.build, ["--resume", str(folder), "--sac.batch-size", "64"])
    assert status == 2
    assert "sac.batch_size (saved 32, given 64)" in capsys.readouterr().err


def test_paper_presets_are_the_papers_settings():
    """The paper preset: SB3's SAC defaults but learning_starts, the preset's TD3 and CAPQL, 40 x 50k steps."""
    from morl_baselines.multi_policy.capql.capql import CAPQL
    from stable_baselines3 import SAC, TD3

    exp1, exp4 = (
        load_script("exp1_td3_action_noise").PRESETS["paper"],
        load_script("exp4_sac_vs_capql").PRESETS["paper"],
    )
    assert (exp4.budget.chunks, exp4.budget.chunk_steps) == (40, 50_000)
    sac_defaults = inspect.signature(SAC.__init__).parameters
    for key, value in vars(exp4.sac).items():
        if key == "learning_starts":
            assert value == 10_000
        elif key == "net_arch":
            assert value == (256, 256)  # SB3's default for SAC's MlpPolicy
        else:
            assert str(value) == str(sac_defaults[key].default), key
    td3 = exp1.td3
    assert (td3.learning_rate, td3.batch_size, td3.net_arch, td3.learning_starts) == (1e-3, 256, (400, 300), 10_000)
    td3_defaults = inspect.signature(TD3.__init__).parameters
    for key in ("buffer_size", "tau", "gamma", "train_freq", "gradient_steps", "policy_delay", "target_policy_noise"):
        assert getattr(td3, key) == td3_defaults[key].default, key
    capql = exp4.capql
    assert (capql.gamma, capql.learning_starts, capql.batch_size, capql.alpha) == (0.99, 1000, 256, 0.005)
    capql_defaults = inspect.signature(CAPQL.__init__).parameters
    for key in ("learning_rate", "tau", "buffer_size", "num_q_nets", "gradient_updates"):
        assert getattr(capql, key) == capql_defaults[key].default, key
    assert exp1.exploration_sigma == exp1.actuator_sigma == 0.1


def test_rl_zoo3_files_hold_the_paper_presets():
    """The shipped rl-zoo3 hyperparameters are the paper presets' values."""
    exp1, exp4 = (
        load_script("exp1_td3_action_noise").PRESETS["paper"],
        load_script("exp4_sac_vs_capql").PRESETS["paper"],
    )
    folder = ROOT / "bh_dyn_env" / "hyperparams"
    sac, td3 = (yaml.safe_load((folder / f"{algo}.yml").read_text()) for algo in ("sac", "td3"))
    total = exp4.budget.chunks * exp4.budget.chunk_steps
    for env_id in ("bh-dyn-v0", "humanoid-lipm-v0", "Humanoid-v4"):
        assert sac[env_id] == {"n_timesteps": total, "policy": "MlpPolicy", "learning_starts": exp4.sac.learning_starts}
        hyper = td3[env_id]
        assert (hyper["learning_rate"], hyper["batch_size"], hyper["learning_starts"]) == (
            exp1.td3.learning_rate, exp1.td3.batch_size, exp1.td3.learning_starts
        )  # fmt: skip
        assert hyper["policy_kwargs"] == f"dict(net_arch={list(exp1.td3.net_arch)})"
        assert (hyper["noise_type"], hyper["noise_std"], hyper["n_timesteps"]) == (
            "normal",
            exp1.exploration_sigma,
            total,
        )


def train_with_rl_zoo3(algo: str, folder: Path, *hyperparams: str) -> tuple[str, Path]:
    """Train ``algo`` on bh-dyn-v0 for 150 steps with rl-zoo3 and the package's file; stdout and the saved model."""
    from importlib.resources import files

    conf = files("bh_dyn_env") / "hyperparams" / f"{algo}.yml"
    command = [
        sys.executable, "-m", "rl_zoo3.train", "--algo", algo, "--env", "bh-dyn-v0", "--gym-packages", "bh_dyn_env",
        "--conf-file", str(conf), "-n", "150", "--hyperparams", "learning_starts:100", "batch_size:16", *hyperparams,
        "--eval-freq", "-1", "--save-freq", "-1", "-f", str(folder), "--seed", "0", "--device", "cpu",
    ]  # fmt: skip
    result = subprocess.run(command, capture_output=True, text=True, timeout=600, cwd=folder)
    assert result.returncode == 0, result.stderr[-3000:]
    (saved,) = (folder / algo).glob("bh-dyn-v0_*/bh-dyn-v0.zip")
    return result.stdout, saved


def test_rl_zoo3_trains_with_the_shipped_file(tmp_path):
    """rl-zoo3 trains SAC on bh-dyn-v0 from the package's file, as benchmarks/README.md shows."""
    from stable_baselines3 import SAC

    stdout, saved = train_with_rl_zoo3("sac", tmp_path)
    assert "learning_starts" in stdout and "Saving to" in stdout
    model = SAC.load(saved, device="cpu")
    assert (model.learning_starts, model.batch_size, model.num_timesteps) == (100, 16, 150)  # the overrides
    assert model.buffer_size == 1_000_000 and model.learning_rate == 3e-4  # the file's SB3 defaults


def test_rl_zoo3_runs_exp1_no_noise_arm(tmp_path):
    """TD3 from the package's file with benchmarks/README.md's no-noise override explores without noise."""
    from stable_baselines3 import TD3

    stdout, saved = train_with_rl_zoo3("td3", tmp_path, "noise_std:0.0")
    assert "Applying normal noise with std 0.0" in stdout
    noise = TD3.load(saved, device="cpu").action_noise
    assert noise is not None and np.array_equal(noise(), np.zeros(14))
