"""benchmarks/perf_env.py runs at tiny sizes and prints every figure (no timing is asserted)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import perf_env  # noqa: E402  (a script, not a package: found through its folder)

# "figure = 0.797: MISSES target >= 0.85", "...: 0.231 s (min 0.229, max 0.281): meets target <= 1.0"
VERDICT = re.compile(r"[=:] ([\d.,]+)(?: s| MB)?(?: \(min [^)]*\))?: (meets|MISSES) target (>=|<=) ([\d.]+)$", re.M)


def test_perf_script_prints_every_figure(tmp_path):
    """The quick preset prints each figure the issue asks for and writes them as JSON."""
    out = tmp_path / "perf.json"
    result = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "perf_env.py"), "--quick", "--json-out", str(out)],
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    )
    text = result.stdout
    for env_id in ("bh-dyn-v0", "mo-bh-dyn-v0", "Humanoid-v5"):
        assert f"{env_id} " in text
    for figure in (
        "unwrapped/floor",
        "make/floor",
        "bare/floor",
        "the full step adds to the bare one",
        "where the target leaves it",
        "reference, 30 s of gait",
        "import bh_dyn_env",
        "gym.make('bh-dyn-v0'), shipped cache",
        "peak RSS",
        "1 process",
        "2 processes",
        "workers' time in the environment",
        "SB3 SAC training steps/s",
        "bh-dyn-v0 / Humanoid-v5",
        "347-dim observation / Humanoid-v5",
    ):
        assert figure in text, figure
    verdicts = VERDICT.findall(text)
    assert sorted((op, float(bound)) for *_, op, bound in verdicts) == sorted(perf_env.TARGETS.values())
    for value, verdict, op, bound in verdicts:  # each verdict agrees with the figure printed beside it
        value, bound = float(value.replace(",", "")), float(bound)
        if value != bound:  # printed rounded: at the bound itself the verdict is the unrounded figure's
            assert (verdict == "meets") == (value >= bound if op == ">=" else value <= bound), (value, op, bound)
    figures = json.loads(out.read_text())
    assert figures["cold"]["reference_samples"] == 3000
    for env_id in ("bh-dyn-v0", "mo-bh-dyn-v0", "Humanoid-v5"):
        assert figures["env"][env_id]["floor"]["median"] > 0
        assert figures["env"][env_id]["unwrapped / floor"]["median"] > 0
    bh = figures["env"]["bh-dyn-v0"]
    assert bh["bare step / floor"]["median"] > 0
    # µs per step from the same repeats as the rates: the slowest floor repeat is the longest step
    assert bh["headroom"]["floor_us"]["max"] == pytest.approx(1e6 / bh["floor"]["min"])
    # --quick: 20 SAC updates per arm in 2 interleaved rounds, one ratio per round
    assert figures["sac"]["updates_per_arm"] == 20 and "2 interleaved rounds" in text
    sac = figures["sac"]["bh-dyn-v0 / Humanoid-v5"]
    assert sac["min"] <= sac["median"] <= sac["max"] and sac["min"] > 0
    for env_id in perf_env.VECTOR_ENVS:  # each vector env beside Gymnasium's own, with its workers' env time
        vector = figures["vector"][env_id]
        assert vector["2 / 1"]["median"] > 0
        for processes in ("1", "2"):
            share = vector["env_share"][processes]
            assert 0 < share["min"] <= share["median"] <= share["max"] < 1, (env_id, processes)
    for arm in perf_env.SAC_ARMS:  # the env's own time within each training round
        share = figures["sac"][arm]["env_share"]
        assert 0 < share["min"] <= share["median"] <= share["max"] < 1, arm


def test_step_headroom_is_what_the_full_step_adds_against_what_the_target_leaves():
    """Floor 100 µs, bare step 125 µs, full step 200 µs: the full step adds 75 µs, and 0.85 leaves
    100 / 0.85 - 125 µs for it (negative: even the bare step is slower than the target)."""
    headroom = perf_env.step_headroom({"floor": [10_000.0], "bare step": [8_000.0], "unwrapped": [5_000.0]})
    assert headroom["floor_us"]["median"] == pytest.approx(100.0)
    assert headroom["added_us"]["median"] == pytest.approx(75.0)
    assert headroom["left_us"]["median"] == pytest.approx(100.0 / 0.85 - 125.0)


def test_the_bare_step_replays_the_environments_states():
    """The bare step takes the environment's physics path: the same workload ends in the same state."""
    actions, resets, final = perf_env.record_workload("bh-dyn-v0", 60)
    env = perf_env.BareStepEnv()
    _, qpos = perf_env.time_env(env, actions, resets)
    observation, *_ = env.step(env.action_space.sample())
    assert np.array_equal(qpos, final)
    assert env.observation_space.contains(observation)


def test_memory_script_reports_growth(tmp_path):
    """benchmarks/memory_long_run.py samples RSS and Python allocations and reports their growth."""
    out = tmp_path / "memory.json"
    cmd = [sys.executable, str(ROOT / "benchmarks" / "memory_long_run.py"), "--steps", "6000", "--warmup", "1000"]
    result = subprocess.run(
        [*cmd, "--samples", "2", "--json-out", str(out)], capture_output=True, text=True, check=True
    )
    assert "RSS" in result.stdout and "Python allocations" in result.stdout
    figures = json.loads(out.read_text())
    assert figures["steps"] == 6000 and len(figures["readings"]) == 2
    assert figures["readings"][-1]["rss_mb"] > 0


def test_cold_starts_run_without_the_gl_backend(monkeypatch):
    """The fresh interpreters import MuJoCo as a script that renders nothing: with MUJOCO_GL=egl, which the
    script used to set, import mujoco also loaded OpenGL and EGL into the measured memory and make's time."""
    monkeypatch.setenv("MUJOCO_GL", "egl")
    code = """
        import json, os, sys
        import mujoco
        print(json.dumps({"gl": os.environ.get("MUJOCO_GL"), "opengl": "OpenGL" in sys.modules}))
    """
    assert perf_env.run_fresh(code) == {"gl": None, "opengl": False}


def test_cold_starts_read_the_packages_bytecode(monkeypatch):
    """With PYTHONDONTWRITEBYTECODE set, as on the CI machine, every fresh interpreter compiled the package from its
    sources (about 30 ms of make) where an installed one reads the bytecode pip wrote: they run without it."""
    monkeypatch.setenv("PYTHONDONTWRITEBYTECODE", "1")
    code = """
        import json, sys
        print(json.dumps({"dont_write": sys.dont_write_bytecode}))
    """
    assert perf_env.run_fresh(code) == {"dont_write": False}


def test_peak_rss_is_the_measured_interpreters_own():
    """The memory figure is the fresh interpreter's own peak: ru_maxrss, which it used to read, keeps the peak of
    the process that forked it, and all fourteen tabled runs reported the perf script's own memory with it."""
    held = np.ones(300 * 2**20 // 8)  # 300 MB resident in the forking process
    figure = perf_env.run_fresh(perf_env.MEMORY_CODE.replace("STEPS", "10"))["peak_rss_mb"]
    assert 20 < figure < held.nbytes / 2**20


def test_reference_accuracy_script():
    """benchmarks/reference_accuracy.py reports each registered env's replay errors and margins, and the torque
    its stance leg needs in single support for every tracked joint."""
    import bh_dyn_env

    result = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "reference_accuracy.py")], capture_output=True, text=True, check=True
    )
    lines = [line for line in result.stdout.splitlines() if "max foot error" in line]
    assert [line.split()[0] for line in lines] == list(bh_dyn_env.ENV_IDS)
    for line in lines:
        foot = float(line.split("max foot error ")[1].split()[0])
        assert foot < 5e-3
    torque = result.stdout.split("above the peak)")[1].strip().splitlines()
    assert [line.split()[0] for line in torque] == list(bh_dyn_env.ENV_IDS)
    bh = dict(re.findall(r"(\w+) ([\d.]+) \(\d+%\)", torque[0]))
    assert set(bh) == {"hip_roll", "hip_yaw", "hip_pitch", "knee", "knee_passive", "ankle_roll", "ankle_pitch"}


def test_stance_forces_reproduce_the_motion():
    """The joint forces and sole wrench of reference_accuracy's inverse dynamics, applied in a forward step,
    give back the accelerations they were computed for (contacts off, as there)."""
    import copy

    import gymnasium as gym
    import reference_accuracy

    from bh_dyn_env.reference.ik import FootFrame

    base = gym.make("bh-dyn-v0").unwrapped
    model = copy.deepcopy(base.model)
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    data, reference = mujoco.MjData(model), base.reference
    qvel, qacc = reference_accuracy.reference_rates(model, reference)
    k = int(np.flatnonzero(reference.stance.sum(axis=1) == 1)[20])  # in the first single support: the right foot
    assert reference.stance[k].tolist() == [True, False]
    foot = FootFrame(model, base.biped_spec.feet[0])
    data.qpos[:], data.qvel[:], data.qacc[:] = reference.qpos[k], qvel[k], qacc[k]
    forces, wrench = reference_accuracy.stance_forces(model, data, foot, base.biped_spec.root_body)
    root = model.body_dofadr[model.body("waist").id]
    np.testing.assert_allclose(forces[root : root + 6], 0.0, atol=1e-9)  # the root is driven by the sole only
    jacobian = np.zeros((6, model.nv))
    mujoco.mj_forward(model, data)
    foot.jacobian(model, data, jacobian[:3], jacobian[3:])
    data.qfrc_applied[:] = forces + jacobian.T @ wrench
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.qacc, qacc[k], atol=1e-6)


def test_perf_script_runs_only_the_sections_asked_for(tmp_path):
    """--sections env profile measures the env against its floor and profiles its step, nothing else."""
    out = tmp_path / "perf.json"
    cmd = [sys.executable, str(ROOT / "benchmarks" / "perf_env.py"), "--quick", "--sections", "env", "profile"]
    result = subprocess.run([*cmd, "--json-out", str(out)], capture_output=True, text=True, check=True, timeout=600)
    assert "unwrapped/floor" in result.stdout
    assert "SB3 SAC" not in result.stdout and "Cold starts" not in result.stdout
    profile = result.stdout.split("== cProfile")[1]
    assert "mj_step" in profile and "bh_dyn_v0.py" in profile  # the physics and the env's own step
    written = json.loads(out.read_text())
    assert list(written) == ["versions", "env", "profile"]
    assert written["versions"]["mujoco"] == mujoco.__version__  # the subprocess runs this interpreter


def test_action_noise_script_measures_the_applied_noise():
    """benchmarks/action_noise_stats.py reads the noise from data.ctrl: its ratios are near 1."""
    script = [sys.executable, str(ROOT / "benchmarks" / "action_noise_stats.py"), "--env-ids", "bh-dyn-v0"]
    result = subprocess.run([*script, "--steps", "2000"], capture_output=True, text=True, check=True)
    line = next(line for line in result.stdout.splitlines() if line.startswith("bh-dyn-v0"))
    mean = float(line.rsplit("mean ", 1)[1])
    assert 0.9 < mean < 1.1


@pytest.mark.parametrize(
    "script, arguments, message",
    [
        ("memory_long_run.py", ["--steps", "5000"], "steps must be at least warmup + samples"),  # an IndexError
        ("memory_long_run.py", ["--samples", "0"], "samples must be at least 2"),  # a ZeroDivisionError
        ("memory_long_run.py", ["--json-out", "no/such/folder/m.json"], "json_out: no folder 'no/such/folder'"),
        ("memory_long_run.py", ["--json-out", "benchmarks"], "json_out: 'benchmarks' is a folder"),  # at the end
        ("perf_env.py", ["--json-out", "benchmarks"], "json_out: 'benchmarks' is a folder"),
        ("memory_long_run.py", ["--env-id", "CartPole-v1"], "CartPole-v1' has a Discrete action space"),  # an assert
        ("action_noise_stats.py", ["--env-ids", "bh-dyn-v0", "nope-v0"], "'nope-v0' is not a registered environment"),
        ("action_noise_stats.py", ["--seed", "-1"], "seed must be non-negative"),  # Gymnasium's traceback
        ("action_noise_stats.py", ["--sigmas"], "sigmas must be one or more"),  # exited 0 with no results
        ("perf_env.py", ["--repeats", "0"], "repeats must be a positive integer"),  # a StatisticsError
        ("perf_env.py", ["--sac-rounds", "0"], "sac_rounds must be a positive integer"),  # a ZeroDivisionError
        ("perf_env.py", ["--steps", "0"], "steps must be a positive integer"),  # "not the same states"
        ("perf_env.py", ["--json-out", "no/such/folder/p.json"], "json_out: no folder 'no/such/folder'"),
        ("memory_long_run.py", ["--warmup", "-1"], "warmup must be non-negative"),
        ("perf_env.py", ["--sac-updates", "1", "--sac-rounds", "2"], "sac_updates (1) must be at least sac_rounds (2)"),
        ("perf_env.py", ["--vector-steps", "0"], "vector_steps must be a positive integer"),
        ("perf_env.py", ["--subprocess-repeats", "0"], "subprocess_repeats must be a positive integer"),
    ],
)
def test_measurement_scripts_refuse_sizes_they_cannot_measure(script, arguments, message):
    """Sizes that would fail after the whole measurement, or with another error, are named before it starts."""
    result = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / script), *arguments], capture_output=True, text=True, cwd=ROOT
    )
    assert result.returncode != 0 and message in " ".join(result.stderr.split()), result.stderr[-2000:]


def test_instruction_count_names_what_valgrind_cannot_run(monkeypatch):
    """A child that valgrind stops (MuJoCo 4.2.0 under valgrind 3.19 dies of SIGILL) ends with the instruction named."""
    import step_instructions

    stderr = "vex amd64->IR: unhandled instruction bytes: 0xC5 0x79 0xD6 0xC1\n==1== Process terminating (SIGILL)\n"

    def valgrind(command, **kwargs):
        return subprocess.CompletedProcess(command, -4, stdout="", stderr=stderr)

    monkeypatch.setattr(step_instructions.subprocess, "run", valgrind)
    with pytest.raises(SystemExit, match=r"valgrind cannot run MuJoCo .*unhandled instruction bytes: 0xC5 0x79"):
        step_instructions.instructions("floor", 1)
    stderr = "Traceback (most recent call last):\nValueError: no such env\n"
    with pytest.raises(SystemExit, match=r"(?s)exit status -4.*ValueError: no such env"):
        step_instructions.instructions("env", 1)
