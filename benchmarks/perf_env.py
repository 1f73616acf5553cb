"""Performance of bh-dyn-env, side by side with its physics floor and Gymnasium's Humanoid-v5.

Prints, from one run: environment steps/s (unwrapped and through ``make``) against the physics
floor (the same actions from the same states through raw ``mj_step(nstep=frame_skip)``), a
bare step that does only what any environment with bh-dyn-v0's observation must (which bounds
what its full step can reach), reference generation time, ``import`` + ``make`` time,
vector-env throughput with 1 and 2 processes (beside Humanoid-v5's, with the share of the workers'
time their environments take), SB3 SAC training steps/s, and the peak memory of one environment.
Every timing is the median of repeated runs, with min and max.

    python benchmarks/perf_env.py                 # full sizes (a few minutes on 2 cores)
    python benchmarks/perf_env.py --quick         # tiny sizes, a smoke check of the script
    python benchmarks/perf_env.py --sections env  # only the env against its floor
    python benchmarks/perf_env.py --sections profile  # where the step's time goes (cProfile)

The package measured is the one ``import bh_dyn_env`` finds, so ``PYTHONPATH=<older checkout>
python benchmarks/perf_env.py --sections env`` measures an older version with the same harness.
"""

from __future__ import annotations

import compileall
import json
import os
import platform
import statistics
import subprocess
import sys
import textwrap
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import gymnasium as gym
import mo_gymnasium as mo_gym
import mujoco
import numpy as np
import tyro

import bh_dyn_env
from bh_dyn_env.envs.bh_dyn_v0 import BHDynEnv

TARGETS = {
    "bh-dyn-v0 unwrapped / floor": (">=", 0.85),
    "reference 30 s, cold (s)": ("<=", 1.0),
    "make, warm cache (s)": ("<=", 0.3),
    "async 2 / 1 processes": (">=", 1.6),
    "SAC bh-dyn-v0 / Humanoid-v5": (">=", 0.95),
    "one env peak RSS (MB)": ("<=", 150.0),
}


@dataclass
class Args:
    """Sizes of the measurements."""

    steps: int = 3000
    """Environment steps per timing run."""
    repeats: int = 7
    """Timing runs per figure; the median is reported with min and max."""
    vector_steps: int = 2000
    """Steps per sub-environment in the vector-env measurement."""
    sac_updates: int = 2000
    """SAC gradient updates timed per arm (after 256 random steps and 20 untimed updates)."""
    sac_rounds: int = 10
    """Interleaved rounds the SAC updates are split into; each round gives one ratio."""
    subprocess_repeats: int = 3
    """Fresh interpreters for the cold-start figures (reference, import + make, memory)."""
    sections: tuple[Literal["env", "cold", "vector", "sac", "profile"], ...] = ("env", "cold", "vector", "sac")
    """Measurements to run: env against its floor, cold starts, vector envs, SAC training; 'profile'
    adds cProfile's table of one workload through the unwrapped bh-dyn-v0."""
    quick: bool = False
    """Tiny sizes, which replace the size options given with it: checks that the script runs and prints every figure."""
    json_out: Path | None = None
    """Also write the figures to this JSON file."""

    def __post_init__(self) -> None:
        if self.quick:
            self.steps, self.repeats, self.vector_steps, self.sac_updates, self.subprocess_repeats = 200, 2, 100, 20, 1
            self.sac_rounds = 2
        for name in ("steps", "repeats", "vector_steps", "sac_rounds", "subprocess_repeats"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be a positive integer, got {getattr(self, name)}")
        if self.sac_updates < self.sac_rounds:
            raise ValueError(f"sac_updates ({self.sac_updates}) must be at least sac_rounds ({self.sac_rounds})")
        if self.json_out is not None and not self.json_out.parent.is_dir():
            raise ValueError(f"json_out: no folder {str(self.json_out.parent)!r} to write {self.json_out.name} into")
        if self.json_out is not None and self.json_out.is_dir():  # found only at the end, after the work
            raise ValueError(f"json_out: {str(self.json_out)!r} is a folder; name the file to write")


def summary(samples: list[float]) -> dict[str, float]:
    return {"median": statistics.median(samples), "min": min(samples), "max": max(samples)}


def record_workload(env_id: str, steps: int, seed: int = 0):
    """Seeded uniform actions and, for each episode start, its step index and reset state.

    Only the first reset is seeded, as in a training loop; re-seeding costs more than a step.
    """
    env = mo_gym.make(env_id)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(env.action_space.low, env.action_space.high, (steps, *env.action_space.shape))
    actions = actions.astype(env.action_space.dtype)
    base = env.unwrapped
    env.reset(seed=seed)
    resets = {0: (seed, base.data.qpos.copy(), base.data.qvel.copy())}
    for k, action in enumerate(actions):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
            resets[k + 1] = (None, base.data.qpos.copy(), base.data.qvel.copy())
    final = base.data.qpos.copy()
    env.close()
    return actions, resets, final


def time_env(env: gym.Env, actions: np.ndarray, resets: dict) -> tuple[float, np.ndarray]:
    """Seconds to step ``env`` through the workload, and its final qpos."""
    step, reset = env.step, env.reset
    env.reset(seed=resets[0][0])  # the generator state the workload was recorded with
    start = time.perf_counter()
    for k, action in enumerate(actions):
        if k in resets and k:
            reset()
        step(action)
    elapsed = time.perf_counter() - start
    return elapsed, env.unwrapped.data.qpos.copy()


def time_floor(env: gym.Env, actions: np.ndarray, resets: dict) -> tuple[float, np.ndarray]:
    """Seconds for raw mj_step through the same actions from the same states, and the final qpos."""
    base = env.unwrapped
    model, data, n = base.model, base.data, base.frame_skip
    low, high = base.action_space.low.astype(np.float64), base.action_space.high.astype(np.float64)
    controls = np.clip(actions, low, high)  # what the environment applies
    mj_step, mj_reset, mj_forward = mujoco.mj_step, mujoco.mj_resetData, mujoco.mj_forward
    start = time.perf_counter()
    for k, ctrl in enumerate(controls):
        if k in resets:
            mj_reset(model, data)
            data.qpos[:], data.qvel[:] = resets[k][1], resets[k][2]
            mj_forward(model, data)
        data.ctrl[:] = ctrl
        mj_step(model, data, nstep=n)
    elapsed = time.perf_counter() - start
    return elapsed, data.qpos.copy()


class BareStepEnv(BHDynEnv):
    """bh-dyn-v0 whose step does only what any environment with its observation must: clip the
    action into ``ctrl``, step the physics, fill ``cfrc_ext`` and gather the observation. No
    action check, reward, tracking or ``info``: its rate bounds what the full step can reach."""

    def step(self, action):
        np.minimum(np.maximum(action, self._ctrl_low), self._ctrl_high, out=self._ctrl)
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        mujoco.mj_rnePostConstraint(self.model, self.data)
        return self._get_obs(), 0.0, False, False, {}


def env_throughput(args: Args) -> dict:
    results = {}
    for env_id in ("bh-dyn-v0", "mo-bh-dyn-v0", "Humanoid-v5"):
        actions, resets, final = record_workload(env_id, args.steps)
        # gym.make as users call it; MO-Gymnasium's make only drops the scalar-reward checker.
        make = mo_gym.make if env_id.startswith("mo-") else gym.make
        arms = {"unwrapped": mo_gym.make(env_id).unwrapped, "make": make(env_id)}
        if env_id == "bh-dyn-v0":
            arms["bare step"] = BareStepEnv()
        times = {name: [] for name in ("floor", *arms)}
        for _ in range(args.repeats):
            # The floor runs right before the unwrapped env, and the other arms after it: each ratio of a
            # repeat compares machine states a few seconds apart.
            elapsed, qpos = time_floor(arms["unwrapped"], actions, resets)
            assert np.array_equal(qpos, final), f"{env_id} floor: not the same states as the environment"
            times["floor"].append(len(actions) / elapsed)
            for name, env in arms.items():
                elapsed, qpos = time_env(env, actions, resets)
                assert np.array_equal(qpos, final), f"{env_id} {name}: the workload did not replay"
                times[name].append(len(actions) / elapsed)
        results[env_id] = {name: summary(v) for name, v in times.items()}
        for name in arms:
            ratios = [e / f for e, f in zip(times[name], times["floor"], strict=True)]
            results[env_id][f"{name} / floor"] = summary(ratios)
        results[env_id]["episodes"] = len(resets)
        if "bare step" in arms:
            results[env_id]["headroom"] = step_headroom(times)
    return results


def step_headroom(times: dict[str, list[float]]) -> dict:
    """Per repeat, in µs per step: what the full step adds to the bare one (action check, reward, tracking,
    ``info``), and what the target ratio to the floor leaves for that."""
    target = TARGETS["bh-dyn-v0 unwrapped / floor"][1]
    per_step = {name: [1e6 / rate for rate in rates] for name, rates in times.items()}
    added = [s - b for s, b in zip(per_step["unwrapped"], per_step["bare step"], strict=True)]
    left = [f / target - b for f, b in zip(per_step["floor"], per_step["bare step"], strict=True)]
    return {"floor_us": summary(per_step["floor"]), "added_us": summary(added), "left_us": summary(left)}


def profile_step(args: Args) -> dict:
    """cProfile's busiest functions over one workload through the unwrapped bh-dyn-v0."""
    import cProfile
    import io
    import pstats

    actions, resets, _ = record_workload("bh-dyn-v0", args.steps)
    env = mo_gym.make("bh-dyn-v0").unwrapped
    profile = cProfile.Profile()
    profile.runcall(time_env, env, actions, resets)
    table = io.StringIO()
    pstats.Stats(profile, stream=table).sort_stats("tottime").print_stats(15)
    return {"steps": args.steps, "table": table.getvalue()}


def run_fresh(code: str) -> dict:
    """Run ``code`` in a fresh interpreter, as a script that renders nothing; it prints one JSON object.

    ``MUJOCO_GL`` is left out: with it, ``import mujoco`` loads OpenGL and EGL (about 8 MB and 60 modules).
    So is ``PYTHONDONTWRITEBYTECODE``, with which every interpreter would read the package from
    its sources, where an installed one reads the bytecode ``pip install`` wrote (see `cold_starts`).
    """
    env = {key: value for key, value in os.environ.items() if key not in ("MUJOCO_GL", "PYTHONDONTWRITEBYTECODE")}
    out = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, check=True, env=env
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


REFERENCE_CODE = """
    import json, time
    import mujoco
    from bh_dyn_env import robot
    from bh_dyn_env.reference import GaitParameters, generate_reference
    model = mujoco.MjModel.from_xml_path(str(robot.SCENE_XML))
    start = time.perf_counter()
    solved = generate_reference(model, robot.BIPED_SPEC, GaitParameters(), 0.01, use_cache=False)
    reference = solved.extended(3000)
    print(json.dumps({"seconds": time.perf_counter() - start, "samples": len(reference), "solved": len(solved)}))
"""

MAKE_CODE = """
    import json, time
    start = time.perf_counter()
    import gymnasium as gym
    import bh_dyn_env
    imported = time.perf_counter()
    env = gym.make("bh-dyn-v0")
    made = time.perf_counter()
    print(json.dumps({"import": imported - start, "make": made - imported}))
"""

MEMORY_CODE = """
    import json, sys
    sys.path.insert(0, HERE)
    from peak_memory import peak_rss_mb
    import numpy as np
    import gymnasium as gym
    import bh_dyn_env
    env = gym.make("bh-dyn-v0")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(STEPS):
        _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 14).astype(np.float32))
        if terminated or truncated:
            env.reset()
    print(json.dumps({"peak_rss_mb": peak_rss_mb()}))
""".replace("HERE", repr(str(Path(__file__).resolve().parent)))


def cold_starts(args: Args) -> dict:
    # Bytecode for the package, as pip writes it at install; an editable install writes it at the
    # first import, unless PYTHONDONTWRITEBYTECODE is set (about 30 ms more on each `make` then).
    compileall.compile_dir(Path(bh_dyn_env.__file__).parent, quiet=1)
    reference = [run_fresh(REFERENCE_CODE) for _ in range(args.subprocess_repeats)]
    make = [run_fresh(MAKE_CODE) for _ in range(args.subprocess_repeats)]
    memory = [run_fresh(MEMORY_CODE.replace("STEPS", str(args.steps))) for _ in range(args.subprocess_repeats)]
    return {
        "reference_30s_cold": summary([r["seconds"] for r in reference]),
        "reference_samples": reference[0]["samples"],
        "reference_solved": reference[0]["solved"],
        "import": summary([m["import"] for m in make]),
        "make_warm_cache": summary([m["make"] for m in make]),
        "peak_rss_mb": summary([m["peak_rss_mb"] for m in memory]),
    }


def round_order(arms: list, round_index: int) -> list:
    """The arms in round ``round_index``'s order, reversed every other round: a drift of the
    machine's speed within a round then falls on each arm alike."""
    return arms if round_index % 2 == 0 else arms[::-1]


class StepClock(gym.Wrapper):
    """Sums the wall time spent in the wrapped environment's ``step`` and ``reset``."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.seconds = 0.0

    def step(self, action):
        start = time.perf_counter()
        result = self.env.step(action)
        self.seconds += time.perf_counter() - start
        return result

    def reset(self, **kwargs):
        start = time.perf_counter()
        result = self.env.reset(**kwargs)
        self.seconds += time.perf_counter() - start
        return result


VECTOR_ENVS = ("bh-dyn-v0", "Humanoid-v5")  # Gymnasium's own env: what its vector envs reach in the same harness


def async_rate(env_id: str, processes: int, steps: int) -> tuple[float, float]:
    """Environment steps/s of an AsyncVectorEnv of ``env_id`` with ``processes`` workers, all workers together
    (start-up excluded), and the share of the workers' time spent in their environments' ``step`` and
    ``reset``; the rest is the vector env's pipes, pickling and waiting on the main process. A sub-env's
    call after its episode ended only resets it (Gymnasium's next-step autoreset), and is not counted."""
    envs = gym.vector.AsyncVectorEnv([lambda: StepClock(gym.make(env_id)) for _ in range(processes)])
    envs.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, *envs.action_space.shape)).astype(np.float32)
    ended = np.zeros(processes, dtype=bool)
    stepped = 0
    env_seconds = sum(envs.get_attr("seconds"))
    start = time.perf_counter()
    for action in actions:
        stepped += processes - int(ended.sum())
        _, _, terminated, truncated, _ = envs.step(action)
        ended = terminated | truncated
    elapsed = time.perf_counter() - start
    env_seconds = sum(envs.get_attr("seconds")) - env_seconds
    envs.close()
    return stepped / elapsed, env_seconds / (processes * elapsed)


def vector_throughput(args: Args) -> dict:
    """Throughput with 1 and 2 processes, in interleaved rounds (see `sac_throughput`)."""
    arms = [(env_id, processes) for env_id in VECTOR_ENVS for processes in (1, 2)]
    rates, shares = {arm: [] for arm in arms}, {arm: [] for arm in arms}
    for round_index in range(args.repeats):
        for arm in round_order(arms, round_index):
            rate, share = async_rate(*arm, args.vector_steps)
            rates[arm].append(rate)
            shares[arm].append(share)
    results = {}
    for env_id in VECTOR_ENVS:
        one, two = rates[env_id, 1], rates[env_id, 2]
        results[env_id] = {
            1: summary(one),
            2: summary(two),
            "2 / 1": summary([b / a for a, b in zip(one, two, strict=True)]),
            "env_share": {n: summary(shares[env_id, n]) for n in (1, 2)},
        }
    return results


SAC_ARMS = {
    "bh-dyn-v0": ("bh-dyn-v0", {}),
    "Humanoid-v5": ("Humanoid-v5", {}),
    # Table II's 455-dim observation makes SAC's networks larger than Humanoid's 348; without
    # cfrc_ext it has 347 dims (and skips mj_rnePostConstraint), near enough to tell the input's cost.
    "bh-dyn-v0, 347-dim obs": ("bh-dyn-v0", {"include_cfrc_ext_in_observation": False}),
}


def sac_model(env_id: str, kwargs: dict, warmup: int, seed: int = 0):
    """An SB3 SAC model on ``env_id`` whose buffer holds ``warmup`` steps and whose kernels have run, and the
    :class:`StepClock` its environment runs under."""
    from stable_baselines3 import SAC

    clock = StepClock(gym.make(env_id, **kwargs))
    model = SAC("MlpPolicy", clock, learning_starts=warmup, batch_size=256, seed=seed, device="cpu")
    model.learn(warmup + 20, progress_bar=False)  # fill the buffer, then a few updates: first calls are slow
    return model, clock


def sac_throughput(args: Args) -> dict:
    """SAC steps/s of every arm, timed in interleaved rounds.

    Each round trains every arm for the same number of updates, in an order that alternates
    between rounds, and the ratios are taken within a round: the machine's speed drifts over
    a measurement this long, and a drift would otherwise land on whichever arm ran last.
    """
    import torch

    torch.set_num_threads(1)
    arms = {label: sac_model(env_id, kwargs, warmup=256) for label, (env_id, kwargs) in SAC_ARMS.items()}
    chunk = max(1, args.sac_updates // args.sac_rounds)
    rates, shares = {label: [] for label in arms}, {label: [] for label in arms}
    for round_index in range(args.sac_rounds):
        for label in round_order(list(arms), round_index):
            model, clock = arms[label]
            env_seconds, start = clock.seconds, time.perf_counter()
            model.learn(chunk, reset_num_timesteps=False, progress_bar=False)
            elapsed = time.perf_counter() - start
            rates[label].append(chunk / elapsed)
            shares[label].append((clock.seconds - env_seconds) / elapsed)  # its steps within training's
    results = {}
    for label, (model, _) in arms.items():
        env = model.get_env()
        results[label] = {
            "steps_per_s": summary(rates[label]),
            "env_share": summary(shares[label]),
            "obs_dim": env.observation_space.shape[0],
        }
        env.close()
    humanoid = rates["Humanoid-v5"]
    for label, key in (("bh-dyn-v0", "bh-dyn-v0 / Humanoid-v5"), ("bh-dyn-v0, 347-dim obs", "347-dim / Humanoid-v5")):
        results[key] = summary([r / h for r, h in zip(rates[label], humanoid, strict=True)])
    results["updates_per_arm"] = chunk * args.sac_rounds
    return results


def fmt(s: dict, unit: str = "", digits: int = 0) -> str:
    """Median with min and max."""
    return f"{s['median']:,.{digits}f}{unit} (min {s['min']:,.{digits}f}, max {s['max']:,.{digits}f})"


def percent(s: dict) -> str:
    """A share's median with min and max."""
    return f"{s['median']:.1%} (min {s['min']:.1%}, max {s['max']:.1%})"


def verdict(name: str, value: float) -> str:
    op, bound = TARGETS[name]
    ok = value >= bound if op == ">=" else value <= bound
    return f"{'meets' if ok else 'MISSES'} target {op} {bound}"


def report_env(figures: dict, args: Args) -> None:
    print("\n== Environment steps/s against the physics floor (raw mj_step, same actions and states) ==")
    for env_id, r in figures["env"].items():
        print(f"{env_id:14s} unwrapped {fmt(r['unwrapped'])}   make {fmt(r['make'])}   floor {fmt(r['floor'])}")
        ratios = (
            f"unwrapped/floor {fmt(r['unwrapped / floor'], digits=3)}   make/floor {fmt(r['make / floor'], digits=3)}"
        )
        print(f"{'':14s} {ratios}   ({r['episodes']} episodes)")
    bh = figures["env"]["bh-dyn-v0"]
    headroom = bh["headroom"]
    print(f"bh-dyn-v0 bare step (clip, physics, cfrc_ext, observation) {fmt(bh['bare step'])}   "
          f"bare/floor {fmt(bh['bare step / floor'], digits=3)}")  # fmt: skip
    print(f"{'':14s} per step: floor {fmt(headroom['floor_us'], ' µs', 1)}; the full step adds to the bare one "
          f"{fmt(headroom['added_us'], ' µs', 1)},")  # fmt: skip
    print(f"{'':14s} where the target leaves it {fmt(headroom['left_us'], ' µs', 1)}")
    ratio = bh["unwrapped / floor"]["median"]
    print(f"bh-dyn-v0 unwrapped / floor = {ratio:.3f}: {verdict('bh-dyn-v0 unwrapped / floor', ratio)}")


def report_cold(figures: dict, args: Args) -> None:
    cold = figures["cold"]
    print("\n== Cold starts (fresh interpreters) ==")
    reference = cold["reference_30s_cold"]
    print(f"reference, 30 s of gait ({cold['reference_samples']} samples: the IK solves {cold['reference_solved']}, "
          f"the launch and one period, which repeats), no cache: {fmt(reference, ' s', 3)}: "
          f"{verdict('reference 30 s, cold (s)', reference['median'])}")  # fmt: skip
    print(f"import bh_dyn_env + gymnasium (registers the ids): {fmt(cold['import'], ' s', 3)}")
    make = cold["make_warm_cache"]
    print(f"gym.make('bh-dyn-v0'), shipped cache, importing MuJoCo and the env's modules: {fmt(make, ' s', 3)}: "
          f"{verdict('make, warm cache (s)', make['median'])}")  # fmt: skip
    rss = cold["peak_rss_mb"]
    print(f"one env, {args.steps} random steps, peak RSS: {fmt(rss, ' MB', 1)}: "
          f"{verdict('one env peak RSS (MB)', rss['median'])}")  # fmt: skip


def report_vector(figures: dict, args: Args) -> None:
    print("\n== AsyncVectorEnv throughput (environment steps/s, all workers, reset-only calls left out) ==")
    for env_id, r in figures["vector"].items():
        shares = r["env_share"]
        print(f"{env_id:14s} 1 process {fmt(r[1])}   2 processes {fmt(r[2])}   2/1 {fmt(r['2 / 1'], digits=2)}")
        print(f"{'':14s} workers' time in the environment: 1 process {percent(shares[1])}, "
              f"2 processes {percent(shares[2])}")  # fmt: skip
    ratio = figures["vector"]["bh-dyn-v0"]["2 / 1"]
    print(f"bh-dyn-v0 2 processes / 1 = {fmt(ratio, digits=2)}: {verdict('async 2 / 1 processes', ratio['median'])}")


def report_sac(figures: dict, args: Args) -> None:
    sac = figures["sac"]
    print(f"\n== SB3 SAC training steps/s, {sac['updates_per_arm']} updates per arm in {args.sac_rounds} interleaved "
          "rounds, batch 256, 1 torch thread ==")  # fmt: skip
    for label in SAC_ARMS:
        arm = sac[label]
        print(f"{label:24s} obs {arm['obs_dim']:3d}   {fmt(arm['steps_per_s'], digits=1)}   "
              f"env share of training time {percent(arm['env_share'])}")  # fmt: skip
    ratio = sac["bh-dyn-v0 / Humanoid-v5"]
    target = verdict("SAC bh-dyn-v0 / Humanoid-v5", ratio["median"])
    print(f"bh-dyn-v0 / Humanoid-v5 = {fmt(ratio, digits=3)}: {target}")
    print(f"bh-dyn-v0 with a 347-dim observation / Humanoid-v5 = {fmt(sac['347-dim / Humanoid-v5'], digits=3)}")


def report_profile(figures: dict, args: Args) -> None:
    print(f"\n== cProfile, {figures['profile']['steps']} steps of the unwrapped bh-dyn-v0 (by own time) ==")
    print(figures["profile"]["table"].strip())


SECTIONS = {
    "env": (env_throughput, report_env),
    "cold": (cold_starts, report_cold),
    "vector": (vector_throughput, report_vector),
    "sac": (sac_throughput, report_sac),
    "profile": (profile_step, report_profile),
}


def versions() -> dict[str, str | int]:
    """What the figures were measured with: runs under other releases or machines compare apart."""
    return {
        "bh_dyn_env": bh_dyn_env.__version__,
        "mujoco": mujoco.__version__,
        "gymnasium": gym.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
    }


def main(args: Args) -> dict:
    run = versions()
    print(f"bh-dyn-env {run['bh_dyn_env']}, MuJoCo {run['mujoco']}, Gymnasium {run['gymnasium']}, "
          f"NumPy {run['numpy']}, Python {run['python']}, {run['cpus']} CPUs, "
          f"steps={args.steps}, repeats={args.repeats}")  # fmt: skip
    figures = {}
    for name in args.sections:
        measure, report = SECTIONS[name]
        figures[name] = measure(args)
        report(figures, args)
    if args.json_out:
        args.json_out.write_text(json.dumps({"versions": run, **figures}, indent=2, default=str))
    return figures


if __name__ == "__main__":
    main(tyro.cli(Args, description=__doc__))
