"""Perturbation wrappers and the robustness evaluation."""

from __future__ import annotations

import dataclasses
import json
import re
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from bh_dyn_env import robot
from bh_dyn_env.evaluation import (
    BASELINES,
    Baseline,
    Condition,
    ConditionResult,
    RobustnessReport,
    as_policy,
    default_conditions,
    evaluate,
    hold_policy,
)
from bh_dyn_env.evaluation import main as evaluation_main
from bh_dyn_env.perturbations import FrictionScale, MassScale, ObservationNoise, Push, RoughTerrain
from bh_dyn_env.reference import GaitParameters


def trajectory(env: gym.Env, seed: int, steps: int = 40) -> np.ndarray:
    """Stacked observations of a seeded PD-hold rollout."""
    obs, _ = env.reset(seed=seed)
    act = hold_policy(env)
    out = [obs]
    for _ in range(steps):
        obs, *_ = env.step(act(obs))
        out.append(obs)
    return np.array(out)


class CloseCount(gym.Wrapper):
    """Counts the close() calls that reach it."""

    closed = 0

    def close(self):
        self.closed += 1
        super().close()


class StepEntry(gym.Wrapper):
    """Records the simulation's joint velocities as each step begins, below the wrappers over it."""

    def step(self, action):
        self.qvel = self.env.unwrapped.data.qvel.copy()
        return self.env.step(action)


WRAPPERS = {
    "push": lambda env: Push(StepEntry(env), speed=0.5, interval=0.1),
    "friction": lambda env: FrictionScale(env, scale=(0.4, 1.6)),
    "mass": lambda env: MassScale(env, scale=(0.7, 1.3)),
    "obs_noise": lambda env: ObservationNoise(env, sigma=0.05),
    "rough": lambda env: RoughTerrain(env, height=0.05, flat_radius=0.0),
}


def make(name: str) -> gym.Env:
    kwargs = {"xml_file": "scene_rough.xml"} if name == "rough" else {}
    return WRAPPERS[name](gym.make("bh-dyn-v0", **kwargs))


def first_kick(pushed: Push, twin: gym.Env) -> np.ndarray:
    """Steps a Push over a StepEntry and its unpushed twin, from the same state, with zero torque for one
    interval and one step more; returns the velocity kick that last step began with, after checking that no
    step before it began with one and that every step's observed velocities are the pushed simulation's."""
    zero = np.zeros(pushed.action_space.shape, dtype=np.float32)
    for step in range(1, pushed.interval_steps + 2):
        obs = pushed.step(zero)[0]
        before = twin.unwrapped.data.qvel.copy()
        twin.step(zero)
        np.testing.assert_array_equal(obs[19:39], pushed.unwrapped.data.qvel)  # the card's qvel slice
        kick = pushed.env.qvel - before
        if step <= pushed.interval_steps:
            np.testing.assert_array_equal(kick, 0.0)
    return kick


def perturbation_draw(name: str, seed: int) -> np.ndarray:
    """What a perturbation drew after ``reset(seed=seed)``: the model fields it scales or shapes, and against
    an unperturbed twin (which draws the same reset noise) the noise on the first observation and the first
    kick. Only the perturbation's own draws: the state, which the env's reset noise moves, is left out."""
    kwargs = {"xml_file": "scene_rough.xml"} if name == "rough" else {}
    env, twin = make(name), gym.make("bh-dyn-v0", **kwargs)
    obs, clean = env.reset(seed=seed)[0], twin.reset(seed=seed)[0]
    noise = obs - clean if name == "obs_noise" else np.zeros(0)
    kick = first_kick(env, twin) if name == "push" else np.zeros(0)
    model = env.unwrapped.model
    return np.concatenate([noise, kick, model.geom_friction[:, 0], model.body_mass, model.hfield_data])


@pytest.mark.parametrize("name", WRAPPERS)
def test_perturbation_reproducible_under_seed(name):
    """The same reset seed reproduces a perturbed run exactly; another seed draws another perturbation (not
    only another start, which the env's own reset noise gives)."""
    first, second = (trajectory(make(name), seed) for seed in (3, 3))
    np.testing.assert_array_equal(first, second)
    np.testing.assert_array_equal(perturbation_draw(name, 3), perturbation_draw(name, 3))
    assert not np.allclose(perturbation_draw(name, 3), perturbation_draw(name, 4))


@pytest.mark.parametrize("name", WRAPPERS)
def test_perturbation_changes_the_run(name):
    """Each perturbation makes the run differ from the nominal one with the same seed."""
    kwargs = {"xml_file": "scene_rough.xml"} if name == "rough" else {}
    nominal = trajectory(gym.make("bh-dyn-v0", **kwargs), seed=3)
    assert not np.allclose(trajectory(make(name), seed=3), nominal)


def test_push_kicks_root_velocity_by_speed():
    """The step after the first interval begins with the root's horizontal velocity `speed` off an unpushed twin's."""
    pushed = Push(StepEntry(gym.make("bh-dyn-v0")), speed=0.7, interval=0.05)  # every 5 steps
    twin = gym.make("bh-dyn-v0")
    pushed.reset(seed=0)
    twin.reset(seed=0)
    kick = first_kick(pushed, twin)
    assert pushed.interval_steps == 5
    assert np.linalg.norm(kick[:2]) == pytest.approx(0.7)
    np.testing.assert_array_equal(kick[2:], 0.0)
    # A reset restarts the count: after 3 steps and a reset, the next kick is again 5 steps away.
    for _ in range(3):
        pushed.step(np.zeros(14, dtype=np.float32))
    pushed.reset(seed=1)
    twin.reset(seed=1)
    assert np.linalg.norm(first_kick(pushed, twin)[:2]) == pytest.approx(0.7)


@pytest.mark.parametrize("refused", [3, 1])
def test_a_refused_step_lands_no_kick(refused):
    """A step the env refuses (a NaN action) neither kicks nor counts: the next step lands the same kick, so the
    run goes on as if the bad call never happened. At the step of a kick (3), the kick stayed in the state, and
    every later one came late; at another step (1), every later kick came a step early."""
    nan = np.full(14, np.nan, dtype=np.float32)
    zero = np.zeros(14, dtype=np.float32)
    runs = []
    for refuse_one in (False, True):
        env = Push(gym.make("bh-dyn-v0"), speed=1.0, interval=0.03)  # a kick every 3 steps
        env.reset(seed=0)
        for k in range(10):
            if refuse_one and k == refused:
                qvel = env.unwrapped.data.qvel.copy()
                with pytest.raises(ValueError, match="action must be finite"):
                    env.step(nan)
                np.testing.assert_array_equal(env.unwrapped.data.qvel, qvel)
            env.step(zero)
        runs.append(env.unwrapped.data.qvel.copy())
    np.testing.assert_array_equal(*runs)


@pytest.mark.parametrize("name", WRAPPERS)
@pytest.mark.parametrize(
    "seed, message", [(-1, "greater or equal to zero"), (1.5, "python integer"), (np.int64(4), "python integer")]
)
def test_a_bad_seed_is_refused_before_the_model_changes(name, seed, message):
    """A seed Gymnasium refuses gets its error from every perturbation, before any changes the model: NumPy's
    own errors came first, and for a NumPy integer MassScale had rescaled the model when the env refused it."""
    env = make(name)
    model = env.unwrapped.model
    before = [field.copy() for field in (model.body_mass, model.geom_friction, model.hfield_data)]
    with pytest.raises(gym.error.Error, match=f"Seed must be .*{message}"):
        env.reset(seed=seed)
    for field, was in zip((model.body_mass, model.geom_friction, model.hfield_data), before, strict=True):
        np.testing.assert_array_equal(field, was)


def test_friction_and_mass_scale_model_fields():
    """Fixed scales multiply the nominal fields; ranges sample within them and restore each reset."""
    env = FrictionScale(gym.make("bh-dyn-v0"), scale=0.5)
    nominal = gym.make("bh-dyn-v0").unwrapped.model
    for seed in (0, 1):  # scaled from the nominal values at each reset, not compounded
        env.reset(seed=seed)
        np.testing.assert_allclose(env.unwrapped.model.geom_friction[:, 0], 0.5 * nominal.geom_friction[:, 0])
        # the sliding friction only: torsional and rolling friction stay as they were
        np.testing.assert_array_equal(env.unwrapped.model.geom_friction[:, 1:], nominal.geom_friction[:, 1:])
    env = MassScale(gym.make("bh-dyn-v0"), scale=(0.8, 1.2))
    for seed in range(3):
        env.reset(seed=seed)
        ratio = env.unwrapped.model.body_mass[1:] / nominal.body_mass[1:]
        assert ((ratio >= 0.8) & (ratio <= 1.2)).all() and np.ptp(ratio) > 0.05  # a factor per link
        total = env.unwrapped.model.body_subtreemass[1]
        assert total == pytest.approx(env.unwrapped.model.body_mass[1:].sum())  # derived constants updated
        inertia_ratio = env.unwrapped.model.body_inertia[1:] / nominal.body_inertia[1:]
        np.testing.assert_allclose(inertia_ratio, np.repeat(ratio[:, None], 3, axis=1))  # each link as its mass


def test_friction_scale_at_its_limit_simulates():
    """At the largest friction FrictionScale accepts (mujoco.mjMAXVAL), the simulation stays finite: the cap lies
    below the frictions that break it (from about 1e155)."""
    nominal = gym.make("bh-dyn-v0").unwrapped.model.geom_friction[:, 0].max()
    env = FrictionScale(gym.make("bh-dyn-v0", terminate_when_unhealthy=False), scale=mujoco.mjMAXVAL / nominal)
    observation, _ = env.reset(seed=0)
    env.action_space.seed(0)
    assert env.unwrapped.model.geom_friction[:, 0].max() == pytest.approx(mujoco.mjMAXVAL)
    for _ in range(30):
        observation, reward, *_ = env.step(env.action_space.sample())
        assert np.isfinite(observation).all() and np.isfinite(reward)
    assert not env.unwrapped.diverged


def test_mass_scale_at_its_limit_simulates():
    """At the smallest scale MassScale accepts, the smallest principal inertia is mujoco.mjMINVAL and MuJoCo steps
    the model without a warning or a divergence."""
    model = gym.make("bh-dyn-v0").unwrapped.model
    values = np.concatenate([model.body_mass, model.body_inertia.ravel()])
    lowest = values[values > 0].min()
    env = MassScale(gym.make("bh-dyn-v0", terminate_when_unhealthy=False), scale=mujoco.mjMINVAL / lowest)
    env.reset(seed=0)
    env.action_space.seed(0)
    scaled = env.unwrapped.model
    assert min(scaled.body_mass[1:].min(), scaled.body_inertia[1:].min()) == pytest.approx(mujoco.mjMINVAL)
    for _ in range(30):
        observation, reward, *_ = env.step(env.action_space.sample())
        assert np.isfinite(observation).all() and np.isfinite(reward)
    assert [w.number for w in env.unwrapped.data.warning] == [0] * len(env.unwrapped.data.warning)


def test_mass_scale_at_its_upper_limit_simulates():
    """At the largest scale MassScale accepts, the robot weighs mujoco.mjMAXVAL and MuJoCo steps it finitely,
    without a warning or a divergence."""
    model = gym.make("bh-dyn-v0").unwrapped.model
    scale = mujoco.mjMAXVAL / max(model.body_mass.sum(), model.body_inertia.max()) * (1 - 1e-9)
    env = MassScale(gym.make("bh-dyn-v0", terminate_when_unhealthy=False), scale=scale)
    observation, _ = env.reset(seed=0)
    env.action_space.seed(0)
    assert env.unwrapped.model.body_subtreemass[1] == pytest.approx(mujoco.mjMAXVAL)
    for _ in range(30):
        assert np.isfinite(observation).all()
        observation, reward, *_ = env.step(env.action_space.sample())
        assert np.isfinite(reward)
    assert [w.number for w in env.unwrapped.data.warning] == [0] * len(env.unwrapped.data.warning)


MODEL_WRITERS = {
    "friction": lambda env: FrictionScale(env, scale=(0.4, 1.6)),
    "mass": lambda env: MassScale(env, scale=(0.7, 1.3)),
    "rough": lambda env: RoughTerrain(env, height=0.05),
}


def model_fields(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    """Copies of the model fields the perturbations write."""
    names = ("body_mass", "body_inertia", "body_subtreemass", "geom_friction", "hfield_data")
    return {name: getattr(model, name).copy() for name in names}


@pytest.mark.parametrize("name", MODEL_WRITERS)
def test_closing_a_model_writer_restores_the_model_and_keeps_the_state(name):
    """close() puts the model's nominal fields back, so a wrapper made later on the same env scales from nominal
    (a fixed scale of 1 had applied the closed wrapper's last draw), and leaves the simulation's state alone."""
    base = CloseCount(gym.make("bh-dyn-v0", xml_file="scene_rough.xml"))
    model, data = base.unwrapped.model, base.unwrapped.data
    nominal = model_fields(model)
    env = MODEL_WRITERS[name](base)
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.full(env.action_space.shape, 0.2, dtype=np.float32))
    assert any(not np.array_equal(now, nominal[key]) for key, now in model_fields(model).items())
    state = [field.copy() for field in (data.qpos, data.qvel, data.xpos)]
    env.close()
    assert base.closed == 1  # the wrapped env is closed too
    for key, now in model_fields(model).items():
        np.testing.assert_array_equal(now, nominal[key], err_msg=key)
    for field, was in zip((data.qpos, data.qvel, data.xpos), state, strict=True):
        np.testing.assert_array_equal(field, was)
    again = MassScale(base, scale=1.0) if name == "mass" else FrictionScale(base, scale=1.0)
    again.reset(seed=1)
    for key, now in model_fields(model).items():
        np.testing.assert_array_equal(now, nominal[key], err_msg=key)


def test_observation_noise_at_its_limit_stays_finite():
    """The largest sigma ObservationNoise accepts, 1% of float64's largest number, leaves every entry finite."""
    env = ObservationNoise(gym.make("bh-dyn-v0"), sigma=np.finfo(np.float64).max / 100)
    observation, _ = env.reset(seed=0)
    env.action_space.seed(0)
    observations = [observation] + [env.step(env.action_space.sample())[0] for _ in range(20)]
    assert np.isfinite(observations).all()
    assert np.abs(observations).max() > 1e305  # the noise is as large as asked, not clipped


def test_observation_noise_statistics():
    """Observation noise has the requested standard deviation."""
    env = ObservationNoise(gym.make("bh-dyn-v0", terminate_when_unhealthy=False), sigma=0.1)
    clean = gym.make("bh-dyn-v0", terminate_when_unhealthy=False)
    noisy_obs, _ = env.reset(seed=0)
    clean_obs, _ = clean.reset(seed=0)
    deltas = [noisy_obs - clean_obs]
    for _ in range(20):
        noisy_obs, *_ = env.step(np.zeros(14, dtype=np.float32))
        clean_obs, *_ = clean.step(np.zeros(14, dtype=np.float32))
        deltas.append(noisy_obs - clean_obs)
    assert np.std(deltas) == pytest.approx(0.1, rel=0.05)


def test_observation_noise_per_entry_and_across_resets():
    """One sigma per entry sets each entry's noise (zero leaves it clean); a reset without a seed continues the
    seeded stream, which the same seeds replay."""
    sigma = np.where(np.arange(455) < 200, 0.0, 0.2)

    def noise(env: gym.Env, seeds: tuple) -> list[np.ndarray]:
        clean = gym.make("bh-dyn-v0")  # reset with the same seeds, it starts where the wrapped env does
        return [env.reset(seed=seed)[0] - clean.reset(seed=seed)[0] for seed in seeds]

    seeds = (5, None, None)
    first, second = (noise(ObservationNoise(gym.make("bh-dyn-v0"), sigma=sigma), seeds) for _ in range(2))
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)
    drawn = np.array(first)
    np.testing.assert_array_equal(drawn[:, :200], 0.0)
    assert drawn[:, 200:].std() == pytest.approx(0.2, rel=0.08)
    assert not np.allclose(drawn[0], drawn[1]) and not np.allclose(drawn[1], drawn[2])  # continued, not restarted


def test_rough_terrain_heights():
    """Bumps stay within [0, height], the start patch is level, and the ground really rises."""
    env = RoughTerrain(gym.make("bh-dyn-v0", xml_file="scene_rough.xml"), height=0.04)
    env.reset(seed=0)
    model, data = env.unwrapped.model, env.unwrapped.data
    heights = model.hfield_data * model.hfield_size[0, 2]
    assert heights.min() >= 0 and heights.max() <= 0.04 + 1e-9 and heights.max() > 0.03
    hit = np.zeros(1, np.int32)

    def ground(x, y):
        return 1.0 - mujoco.mj_ray(model, data, np.array([x, y, 1.0]), np.array([0, 0, -1.0]), None, 1, -1, hit)

    assert ground(0.6, 0.2) == pytest.approx(0.0, abs=1e-6)  # beside the robot, inside the level patch
    assert max(ground(x, y) for x in np.linspace(-1, 1, 9) for y in np.linspace(2, 6, 9)) > 0.01


def test_rough_terrain_changes_at_every_reset():
    """Each reset draws new ground, with a seed or without one (the generator continues)."""
    env = RoughTerrain(gym.make("bh-dyn-v0", xml_file="scene_rough.xml"))
    grounds = []
    for seed in (0, None, None):
        env.reset(seed=seed)
        grounds.append(env.unwrapped.model.hfield_data.copy())
    assert not np.array_equal(grounds[0], grounds[1]) and not np.array_equal(grounds[1], grounds[2])


def test_random_baseline_is_seeded():
    """The random baseline's actions repeat for a seed and change with it."""
    from bh_dyn_env.evaluation import random_policy

    def actions(seed: int) -> np.ndarray:
        policy = random_policy(gym.make("bh-dyn-v0"), seed=seed)
        return np.array([policy(None) for _ in range(5)])

    np.testing.assert_array_equal(actions(0), actions(0))
    assert not np.allclose(actions(0), actions(1))


def test_random_baseline_episodes_depend_on_their_seed_alone():
    """Under evaluate, the random baseline's episode of a seed is the same whichever seeds ran before it: its
    generator was seeded once per condition, and seed 1's episode changed with the list of seeds."""
    nominal = default_conditions()[:1]

    def episodes(seeds):
        report = evaluate(BASELINES["random"], conditions=nominal, seeds=seeds, max_steps=60)
        return {e.seed: (e.steps, e.energy) for e in report.conditions[0].episodes}

    both, alone, reversed_ = episodes((0, 1)), episodes((1,)), episodes((1, 0))
    assert both[1] == alone[1] == reversed_[1] and both[0] == reversed_[0]
    assert both[0] != both[1]


def test_the_rough_condition_puts_bumps_within_the_first_steps():
    """rough_0.03 keeps level only the ground the robot stands on: 0.3 m to 0.5 m ahead of the start it has
    bumps. RoughTerrain's default 0.8 m of level ground was never left by policies that fall within a few steps."""
    rough = next(c for c in default_conditions() if c.name == "rough_0.03")
    assert "beyond 0.3 m of level ground" in rough.description
    env = rough.wrap(gym.make("bh-dyn-v0", **rough.env_kwargs))
    env.reset(seed=0)
    model = env.unwrapped.model
    h = model.hfield("terrain").id
    nrow, ncol, (rx, ry, elevation, _) = model.hfield_nrow[h], model.hfield_ncol[h], model.hfield_size[h]
    heights = model.hfield_data[model.hfield_adr[h] :][: nrow * ncol].reshape(nrow, ncol) * elevation
    cx, cy = model.geom("floor").pos[:2]  # the height field's geom
    x, y = cx + np.linspace(-rx, rx, ncol), cy + np.linspace(-ry, ry, nrow)
    ahead = heights[(y > 0.3) & (y < 0.5)][:, np.abs(x) < 0.3]  # along the walking direction, +y
    standing = heights[np.abs(y) < 0.25][:, np.abs(x) < 0.25]
    assert ahead.max() > 0.005 and np.all(standing == 0.0)


def test_rough_terrain_redraws_in_an_open_renderer():
    """A reset's new height field reaches a renderer already open: the same pose over other ground looks
    different (the GPU copy of the heights would otherwise stay the first reset's)."""
    env = RoughTerrain(gym.make("bh-dyn-v0", xml_file="scene_rough.xml", render_mode="rgb_array", width=96,
                                height=72), height=0.1, flat_radius=0.0)  # fmt: skip
    base = env.unwrapped
    env.reset(seed=0)
    pose = base.data.qpos.copy(), base.data.qvel.copy()
    first = env.render()
    env.reset(seed=1)
    base.set_state(*pose)
    second = env.render()
    env.reset(seed=0)
    base.set_state(*pose)
    np.testing.assert_array_equal(env.render(), first)  # the same ground and pose: the same frame
    assert not np.array_equal(second, first)
    env.close()


def test_stacked_perturbations_draw_independently():
    """Two ObservationNoise wrappers on each other add independent noise (std sqrt(2) sigma, not 2 sigma)."""
    base = gym.make("bh-dyn-v0")
    stacked = ObservationNoise(ObservationNoise(base, sigma=0.05), sigma=0.05)
    observation, _ = stacked.reset(seed=0)
    clean = ObservationNoise(gym.make("bh-dyn-v0"), sigma=0.0).reset(seed=0)[0]
    assert (observation - clean).std() == pytest.approx(0.05 * np.sqrt(2), rel=0.08)


def test_observation_noise_and_action_noise_draw_from_streams_of_their_own():
    """Both draw standard normals from a child of the reset seed; under one seed they are unrelated. With the
    stream shared, the observation noise of the reset repeated the action noise of the first step."""
    from bh_dyn_env.wrappers import ActionNoise

    sigma = 0.05
    noisy = ObservationNoise(ActionNoise(gym.make("bh-dyn-v0"), sigma=sigma), sigma=sigma)
    clean = gym.make("bh-dyn-v0")
    half_range = (noisy.action_space.high - noisy.action_space.low) / 2
    for seed in range(3):
        observation_noise = (noisy.reset(seed=seed)[0] - clean.reset(seed=seed)[0]) / sigma
        noisy.step(np.zeros(14, dtype=np.float32))
        action_noise = noisy.unwrapped.data.ctrl / (sigma * half_range)
        assert np.abs(action_noise).max() > 0.1 and not np.isclose(action_noise, observation_noise[:14]).any()


@pytest.mark.parametrize(
    "stack",
    [
        lambda env: FrictionScale(FrictionScale(env, scale=2.0), scale=0.5),
        lambda env: MassScale(FrictionScale(MassScale(env, scale=2.0), scale=0.5), scale=1.1),
        lambda env: RoughTerrain(RoughTerrain(env, height=0.01), height=0.05),
    ],
)
def test_model_writing_wrappers_refuse_a_copy_beneath(stack):
    """A copy beneath writes the model last, at its reset: x2 under x0.5 gave x2, not x1. Stacking is refused."""
    with pytest.raises(ValueError, match="already wrapped in"):
        stack(gym.make("bh-dyn-v0", xml_file="scene_rough.xml"))


def test_wrapped_spec_with_array_arguments_round_trips_through_json():
    """Array arguments are recorded as lists and NumPy scalars as numbers: spec.to_json() raised on an ndarray
    and on a float32, and the remade env matches."""
    from bh_dyn_env.wrappers import ActionNoise

    env = ActionNoise(gym.make("bh-dyn-v0"), sigma=np.full(14, 0.1))
    env = MassScale(Push(env, speed=np.float32(0.5)), scale=(np.float32(0.9), np.float64(1.1)))
    env = FrictionScale(ObservationNoise(env, sigma=np.full(455, 0.01)), scale=np.array([0.5, 0.6]))
    remade = gym.make(gym.envs.registration.EnvSpec.from_json(env.spec.to_json()))
    np.testing.assert_array_equal(remade.reset(seed=0)[0], env.reset(seed=0)[0])
    action = np.full(14, 0.2, dtype=np.float32)
    np.testing.assert_array_equal(remade.step(action)[0], env.step(action)[0])


def test_efficiency_reward_weighs_the_scaled_robot():
    """Under MassScale the efficiency term's M g is the scaled robot's, as the evaluation's cost of transport is."""
    nominal = gym.make("bh-dyn-v0").unwrapped
    assert nominal.robot_weight == pytest.approx(33.1 * 9.81, rel=1e-3)  # the card's 33.1 kg
    weight = 1.5 * nominal.robot_weight
    env = MassScale(gym.make("bh-dyn-v0"), scale=1.5)
    env.reset(seed=0)
    for _ in range(20):
        *_, info = env.step(np.full(14, 0.3, dtype=np.float32))
    dt = env.unwrapped.dt
    transport = weight * np.hypot(info["x_velocity"], info["y_velocity"]) * dt
    expected = 5.0 * transport / (transport + info["mechanical_energy"] + 1e-3)  # the card's bounded form
    assert info["reward_efficiency"] == pytest.approx(expected, rel=1e-9)


def test_different_model_scales_compose():
    """Friction and mass scaling write different fields, so they stack."""
    env = FrictionScale(MassScale(gym.make("bh-dyn-v0"), scale=1.2), scale=0.5)
    friction, mass = env.unwrapped.model.geom_friction[:, 0].copy(), env.unwrapped.model.body_mass.copy()
    env.reset(seed=0)
    np.testing.assert_allclose(env.unwrapped.model.geom_friction[:, 0], 0.5 * friction)
    np.testing.assert_allclose(env.unwrapped.model.body_mass, 1.2 * mass)


def test_scales_and_push_accept_arrays_and_any_humanoid():
    """A (low, high) NumPy array is a scale range, and Push kicks a named body of any MuJoCo env."""
    env = FrictionScale(gym.make("bh-dyn-v0"), scale=np.array([0.5, 0.6]))
    nominal = env.unwrapped.model.geom_friction[:, 0].copy()
    env.reset(seed=0)
    ratio = env.unwrapped.model.geom_friction[:, 0] / nominal
    assert 0.5 <= ratio[0] <= 0.6 and np.allclose(ratio, ratio[0])
    push = Push(gym.make("Humanoid-v5"), speed=1.0, interval=0.015, root_body="torso")
    push.reset(seed=0)
    for _ in range(2):  # the kick after the first step lands as the second begins
        push.step(np.zeros(17, dtype=np.float32))
    assert np.hypot(*push.unwrapped.data.qvel[:2]) > 0.5


SCALE = "scale must be a positive number or a (low, high) pair of them, got "
SIGMA = "sigma must be a number or an array of shape (455,), got "


def _uint8_observations(env: gym.Env) -> gym.Env:
    """``env`` with its observations as bytes, as an image env's are."""
    space = gym.spaces.Box(0, 255, env.observation_space.shape, np.uint8)
    return gym.wrappers.TransformObservation(env, lambda obs: np.clip(obs, 0, 255).astype(np.uint8), space)


ROUGH_SCENE = {"xml_file": "scene_rough.xml"}


@pytest.mark.parametrize(
    "factory, message",
    [
        (lambda: Push(gym.make("bh-dyn-v0"), speed=-1.0), "speed must be a non-negative number, got -1.0"),
        (lambda: Push(gym.make("bh-dyn-v0"), interval=0.0), "interval must be a positive number, got 0.0"),
        (lambda: Push(gym.make("bh-dyn-v0"), root_body="right_foot"), "'right_foot' is not a body with a free joint"),
        (lambda: Push(gym.make("bh-dyn-v0"), root_body=3), "root_body must be a body name, got 3"),
        (lambda: Push(gym.make("Humanoid-v5")), "root_body is needed"),
        (lambda: FrictionScale(gym.make("bh-dyn-v0"), scale=(1.0,)), SCALE + "(1.0,)"),
        (lambda: FrictionScale(gym.make("bh-dyn-v0"), scale=(1.5, 0.5)), "with low <= high, got (1.5, 0.5)"),
        (lambda: MassScale(gym.make("bh-dyn-v0"), scale=0.0), SCALE + "0.0"),
        # A friction of about 1e155 turned the first observation NaN.
        (lambda: FrictionScale(gym.make("bh-dyn-v0"), scale=1e200), "scale 1e+200 gives a friction of 9e+199, above"),
        (
            lambda: FrictionScale(gym.make("bh-dyn-v0"), scale=(0.5, 2e10)),
            "gives a friction of 1.8e+10, above MuJoCo's",
        ),
        (lambda: Push(gym.make("bh-dyn-v0"), speed=None), "speed must be a non-negative number, got None"),
        (lambda: FrictionScale(gym.make("bh-dyn-v0"), scale="ab"), SCALE + "'ab'"),
        (lambda: MassScale(gym.make("bh-dyn-v0"), scale=(0.9, "1.1")), SCALE + "(0.9, '1.1')"),
        (lambda: ObservationNoise(gym.make("bh-dyn-v0"), sigma=-0.1), "sigma must be finite and non-negative"),
        (lambda: ObservationNoise(gym.make("bh-dyn-v0"), sigma="loud"), SIGMA + "'loud'"),
        (lambda: ObservationNoise(gym.make("bh-dyn-v0"), sigma=[0.1, 0.2]), SIGMA + "[0.1, 0.2]"),
        (
            lambda: ObservationNoise(gym.make("bh-dyn-v0"), sigma=np.ma.array(np.full(455, 0.1), mask=[1] + [0] * 454)),
            "sigma has masked",
        ),
        (lambda: RoughTerrain(gym.make("bh-dyn-v0")), "make the env with xml_file='scene_rough.xml'"),
        (lambda: RoughTerrain(gym.make("bh-dyn-v0", **ROUGH_SCENE), height=0.5), "height must be in [0, 0.1]"),
        # Finer than the height field's samples: the bump grid asked for hundreds of TiB.
        (lambda: RoughTerrain(gym.make("bh-dyn-v0", **ROUGH_SCENE), wavelength=1e-6), "spacing (0.05 m), got 1e-06"),
        (lambda: ObservationNoise(gym.make("bh-dyn-v0"), sigma="0.05"), SIGMA + "'0.05'"),
        (lambda: ObservationNoise(gym.make("FrozenLake-v1")), "a Box observation space of floats, got Discrete(16)"),
        # Noisy bytes wrapped around or were truncated.
        (lambda: ObservationNoise(_uint8_observations(gym.make("bh-dyn-v0"))), "got Box(0, 255, (455,), uint8)"),
        # At 1e308, 35 of the first observation's 455 entries came out infinite.
        (lambda: ObservationNoise(gym.make("bh-dyn-v0"), sigma=1e308), "at most 1.8e+306 for a float64 observation"),
        (
            lambda: ObservationNoise(gym.make("bh-dyn-v0"), sigma=np.r_[np.full(454, 0.1), 2e306]),
            "at most 1.8e+306 for a float64 observation, got 2e+306",
        ),
        # Links of 1e-21 to 1e-19 kg: MuJoCo warned of a singular inertia matrix and stepped on.
        (lambda: MassScale(gym.make("bh-dyn-v0"), scale=1e-20), "gives a link a mass or inertia of 6.05e-25, below"),
        (lambda: MassScale(gym.make("bh-dyn-v0"), scale=(1e-12, 1.0)), "of 6.05e-17, below MuJoCo's minimum"),
        # At 1e307 the subtree masses overflowed to inf, and the observation and the reward turned NaN.
        (lambda: MassScale(gym.make("bh-dyn-v0"), scale=1e9), "gives a mass or inertia of 3.31e+10, above MuJoCo's"),
        (lambda: MassScale(gym.make("bh-dyn-v0"), scale=(0.5, 1e9)), "of 3.31e+10, above MuJoCo's limit mjMAXVAL"),
        (lambda: Push(gym.make("CartPole-v1"), root_body="pole"), "Push needs a MuJoCo environment"),
        (lambda: FrictionScale(gym.make("CartPole-v1")), "FrictionScale needs a MuJoCo environment"),
        (lambda: RoughTerrain(gym.make("CartPole-v1")), "RoughTerrain needs a MuJoCo environment"),
        (lambda: hold_policy(gym.make("CartPole-v1")), "hold_policy needs a MuJoCo environment"),
    ],
)
def test_perturbation_argument_errors(factory, message):
    """Bad wrapper arguments, or an env the wrapper cannot act on, raise a ValueError naming them and what is
    wrong."""
    with pytest.raises(ValueError, match=re.escape(message)):
        factory()


FLOOR = 'type="hfield" hfield="terrain" pos="0 14 0"'


@pytest.mark.parametrize(
    "edits, message",
    [
        # The bumps' grid came from no geom: an IndexError.
        ([(FLOOR, 'type="plane" size="2 16 0.1" pos="0 14 0"')], "needs a geom of the 'terrain' height field: no geom"),
        # Bumps rising from 0.1 m, with the robot starting at the floor's z = 0.
        ([(FLOOR, FLOOR.replace('0 14 0"', '0 14 0.1"'))], "unrotated and at z = 0, got body 0, pos [0.0, 14.0, 0.1]"),
        ([(FLOOR, FLOOR + ' quat="0 0 0 1"')], "quat [0.0, 0.0, 0.0, 1.0]"),
        # In a body of its own, the geom's pos is not where the grid's world coordinates put it.
        (
            [('<geom name="floor"', '<body name="ground"><geom name="floor"'), ('0.0001"/>', '0.0001"/></body>')],
            "got body 1",
        ),
    ],
)
def test_rough_terrain_needs_its_height_field_level_at_z_0(edits, message, tmp_path):
    """A model whose terrain height field has no geom, or one raised, turned or in a body, is refused with what is
    wrong."""
    xml = robot.XML_DIR
    scene = (xml / "scene_rough.xml").read_text().replace('file="bh_biped.xml"', f'file="{xml / "bh_biped.xml"}"')
    for old, new in edits:
        assert scene.count(old) == 1
        scene = scene.replace(old, new)
    path = tmp_path / "scene.xml"
    path.write_text(scene)
    with pytest.raises(ValueError, match=re.escape(message)):
        RoughTerrain(gym.make("bh-dyn-v0", xml_file=str(path)))


@pytest.mark.parametrize(
    "env_id, baseline", [("bh-dyn-v0", "hold"), ("bh-dyn-v0", "zero"), ("humanoid-lipm-v0", "hold")]
)
def test_episode_figures_follow_their_definitions(env_id, baseline):
    """Distance (along the robot's walking direction), speed, energy and the RMS tracking errors of an episode,
    recomputed from its own rollout: one that stands to the end, one that falls early, and the humanoid's."""
    max_steps = 60
    report = evaluate(BASELINES[baseline], env_id, default_conditions(env_id)[:1], seeds=(0,), max_steps=max_steps)
    episode = report.conditions[0].episodes[0]
    env = gym.make(env_id, max_episode_steps=max_steps)
    _, info = env.reset(seed=0)
    base = env.unwrapped
    act, start = BASELINES[baseline].make(env), np.array(info["com"])
    energy, com, feet, joints = 0.0, [], [], []
    obs, steps, terminated, truncated = None, 0, False, False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(act(obs))
        steps += 1
        com_sq, feet_sq, joint_sq = info["tracking_error"]
        energy += info["mechanical_energy"]
        com.append(np.sqrt(com_sq))
        feet.append(np.sqrt(feet_sq / 2))  # RMS over the two soles
        joints.append(np.sqrt(joint_sq / len(base.tracked_joints)))  # RMS over the tracked joints
    distance = float((info["com"] - start) @ np.array(base.biped_spec.forward))
    assert episode.steps == steps and episode.survived == (not terminated)
    assert (steps < max_steps) == (baseline == "zero")  # the unpowered robot falls within the 0.6 s
    assert episode.distance == pytest.approx(distance)
    assert episode.speed == pytest.approx(distance / (steps * base.dt))
    assert episode.energy == pytest.approx(energy)
    assert episode.com_error == pytest.approx(np.mean(com))
    assert episode.feet_error == pytest.approx(np.mean(feet))
    assert episode.joint_error == pytest.approx(np.mean(joints))


def test_condition_summary_is_the_episodes_mean_and_population_std():
    """A condition's summary, recomputed from its episodes: survival rate, and per quantity the mean and the
    population std of the episodes that have it (the random baseline's falls leave no cost of transport)."""
    report = evaluate(BASELINES["random"], conditions=default_conditions()[:1], seeds=range(4), max_steps=80,
                      policy_name="uniform torques")  # fmt: skip
    assert report.policy == "uniform torques"
    (condition,) = report.conditions
    episodes, summary = condition.episodes, condition.summary()
    assert [e.seed for e in episodes] == [0, 1, 2, 3] and summary["episodes"] == 4
    assert summary["survival_rate"] == pytest.approx(np.mean([e.survived for e in episodes]))
    for key in ("distance", "speed", "energy", "cost_of_transport", "com_error", "feet_error", "joint_error"):
        values = [getattr(e, key) for e in episodes if getattr(e, key) is not None]
        if not values:
            assert summary[key] is None and summary[f"{key}_std"] is None, key
            continue
        assert summary[key] == pytest.approx(np.mean(values)), key
        assert summary[f"{key}_std"] == pytest.approx(np.std(values), abs=1e-12), key
    assert len({e.distance for e in episodes}) == 4  # the seeds give four different episodes, so the std is no 0
    # Survivors and falls, a cost of transport for some episodes only: the rate and the std over those that have one.
    mixed = [dataclasses.replace(e, survived=k % 2 == 0, cost_of_transport=None if k == 3 else 0.5 + k)
             for k, e in enumerate(episodes)]  # fmt: skip
    condition = ConditionResult("mixed", "survivors and falls", tuple(mixed))
    summary = condition.summary()
    assert summary["survival_rate"] == 0.5
    assert summary["cost_of_transport"] == pytest.approx(1.5)
    assert summary["cost_of_transport_std"] == pytest.approx(np.std([0.5, 1.5, 2.5]))  # population: ddof=0
    # The mean's count is reported beside it: three of the four episodes have a cost of transport.
    assert summary["cost_of_transport_episodes"] == 3 and summary["episodes"] == 4
    assert "1.50 (3/4)" in RobustnessReport("bh-dyn-v0", "mixed", 1000, (0, 1, 2, 3), (condition,)).table()


def test_evaluate_reports_every_quantity(tmp_path):
    """evaluate() measures each condition over the seeds; the report saves and plots."""
    conditions = [c for c in default_conditions() if c.name in ("nominal", "push_0.6")]
    report = evaluate(BASELINES["hold"], conditions=conditions, seeds=(0, 1), max_steps=250)
    assert [c.name for c in report.conditions] == ["nominal", "push_0.6"]
    nominal = report.conditions[0].summary()
    assert nominal["survival_rate"] == 1.0 and nominal["episodes"] == 2
    assert all(e.steps == 250 for e in report.conditions[0].episodes)
    assert report.conditions[1].summary() != nominal  # the kick at 2 s acts within the episode
    assert nominal["joint_error"] > 0 and nominal["com_error"] > 0 and nominal["energy"] > 0
    saved = json.loads(report.save_json(tmp_path / "r.json").read_text())
    assert saved["conditions"]["push_0.6"]["summary"]["episodes"] == 2
    assert report.plot(tmp_path / "r.png").stat().st_size > 10_000
    assert "push_0.6" in report.table()


def test_pushes_beyond_the_episode_warn():
    """A push condition whose first kick cannot act before max_steps warns that it measures the nominal gait."""
    pushed = [c for c in default_conditions() if c.name == "push_0.3"]
    with pytest.warns(UserWarning, match="'push_0.3' kicks every 200 steps, but max_steps=200") as warned:
        evaluate(BASELINES["zero"], conditions=pushed, seeds=(0,), max_steps=200)
    assert warned[0].filename == __file__  # the line that called evaluate
    often = Condition("often", "", lambda env: Push(env, speed=0.3, interval=0.04))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        evaluate(BASELINES["zero"], conditions=[often], seeds=(0,), max_steps=5)


def test_zero_policy_falls_and_has_no_cost_of_transport():
    """With zero torque the robot falls: survival 0, and no CoT without forward progress."""
    report = evaluate(BASELINES["zero"], conditions=[Condition("nominal", "")], seeds=(0, 1), max_steps=300)
    summary = report.conditions[0].summary()
    assert summary["survival_rate"] == 0.0
    for episode in report.conditions[0].episodes:
        assert episode.steps < 100
        assert episode.distance <= 0.05 and episode.cost_of_transport is None  # a fall in place has no CoT


class ForwardLaunch(gym.Wrapper):
    """Starts each episode with the waist moving forward (+y) at 1 m/s, so the robot travels."""

    def reset(self, **kwargs):
        result = self.env.reset(**kwargs)
        self.env.unwrapped.data.qvel[1] = 1.0
        return result


def test_cost_of_transport_is_energy_over_weight_distance():
    """CoT is the episode's energy over weight (33.1 kg) times distance; None below 5 cm of progress."""
    launched = Condition("launched", "1 m/s forward at reset", ForwardLaunch)
    report = evaluate(BASELINES["hold"], conditions=[Condition("nominal", ""), launched], seeds=(1,), max_steps=100)
    standing, moving = (condition.episodes[0] for condition in report.conditions)
    assert standing.distance < 0.05 and standing.cost_of_transport is None
    assert moving.distance > 0.05 and moving.energy > 0
    assert moving.cost_of_transport == pytest.approx(moving.energy / (33.1 * 9.81 * moving.distance), rel=1e-3)
    heavier = Condition("heavier", "1.2 x mass, launched", lambda env: ForwardLaunch(MassScale(env, scale=1.2)))
    (heavy,) = evaluate(BASELINES["hold"], conditions=[heavier], seeds=(1,), max_steps=100).conditions[0].episodes
    assert heavy.distance > 0.05  # the first episode's weight is the scaled robot's, read after its reset
    assert heavy.cost_of_transport == pytest.approx(heavy.energy / (1.2 * 33.1 * 9.81 * heavy.distance), rel=1e-3)


def test_policy_adapters():
    """SB3 models (acting deterministically), morl-baselines agents with weights (the weights given) and
    callables all become obs -> action."""
    from morl_baselines.multi_policy.capql.capql import CAPQL
    from stable_baselines3 import SAC

    env = gym.make("bh-dyn-v0")
    obs, _ = env.reset(seed=0)
    model = SAC("MlpPolicy", env, seed=0, device="cpu")
    sac = as_policy(model)
    assert env.action_space.contains(sac(obs))
    np.testing.assert_array_equal(sac(obs), model.predict(obs, deterministic=True)[0])
    np.testing.assert_array_equal(sac(obs), sac(obs))  # SAC's sampled actions would differ
    import mo_gymnasium as mo_gym

    agent = CAPQL(mo_gym.make("mo-bh-dyn-v0"), log=False, seed=0, device="cpu")
    capql = as_policy(agent, weights=[0.2, 0.3, 0.5])
    assert capql(obs).shape == (14,)
    np.testing.assert_array_equal(capql(obs), agent.eval(obs, np.array([0.2, 0.3, 0.5], dtype=np.float32)))
    assert not np.array_equal(capql(obs), as_policy(agent, weights=[1.0, 0.0, 0.0])(obs))  # saturated, yet moved
    assert as_policy(lambda o: np.zeros(14))(obs).shape == (14,)
    with pytest.raises(ValueError, match="weights"):
        as_policy(lambda o: o, weights=[1, 0, 0])
    for weights in ([np.nan, 1.0, 0.0], "abc", [1.0, 0.0]):  # reached the agent, or failed in NumPy unnamed
        with pytest.raises(ValueError, match="weights must be 3 finite non-negative numbers"):
            as_policy(agent, weights=weights)


def test_conditions_for_other_bipeds_skip_the_bh_rough_scene():
    """The humanoid gets every condition but rough ground, whose scene exists for the BH only."""
    names = {c.name for c in default_conditions("humanoid-lipm-v0")}
    assert names == {c.name for c in default_conditions("bh-dyn-v0")} - {"rough_0.03"}
    with pytest.warns(UserWarning, match="kicks every 133 steps, but max_steps=20"):  # 2 s of 0.015 s steps
        report = evaluate(BASELINES["zero"], env_id="humanoid-lipm-v0", seeds=(0,), max_steps=20)
    assert {c.name for c in report.conditions} == names
    every = {c.name for c in default_conditions("bh-dyn-v0")}
    # The form that imports the package, and the unversioned ids gym.make resolves (they lost rough ground).
    for env_id in ("bh_dyn_env:bh-dyn-v0", "bh-dyn", "mo-bh-dyn"):
        assert {c.name for c in default_conditions(env_id)} == every, env_id


def test_evaluate_argument_errors():
    """Bad evaluate() arguments raise ValueErrors naming the problem."""
    with pytest.raises(ValueError, match="seeds"):
        evaluate(BASELINES["zero"], seeds=())
    with pytest.raises(ValueError, match="max_steps"):
        evaluate(BASELINES["zero"], max_steps=0)
    with pytest.raises(ValueError, match="unique"):
        evaluate(BASELINES["zero"], conditions=[Condition("a", ""), Condition("a", "")])
    with pytest.raises(ValueError, match="not an environment of bh_dyn_env"):
        evaluate(Baseline("zero", lambda env: lambda obs: np.zeros(17)), env_id="Humanoid-v5", seeds=(0,))
    with pytest.raises(ValueError, match="max_episode_steps"):
        evaluate(BASELINES["zero"], env_kwargs={"max_episode_steps": 10})
    with pytest.raises(ValueError, match="terminate_when_unhealthy"):
        evaluate(BASELINES["zero"], env_kwargs={"terminate_when_unhealthy": False})
    with pytest.raises(ValueError, match="condition 'long'.*max_episode_steps"):
        evaluate(BASELINES["zero"], conditions=[Condition("long", "", env_kwargs={"max_episode_steps": 5})])


@pytest.mark.parametrize(
    "arguments, message",
    [
        ({"seeds": (0.7, 1.9)}, "seeds must be one or more non-negative integers"),  # were truncated to (0, 1)
        ({"seeds": "01"}, "seeds must be one or more"),
        ({"seeds": (True,)}, "seeds must be one or more"),
        ({"seeds": 5}, "seeds must be one or more"),
        ({"seeds": (-1,)}, "seeds must be one or more"),  # failed inside SeedSequence
        ({"seeds": {0, 1}}, "in order"),
        ({"seeds": (0, 0)}, "seeds must be distinct"),  # counted one episode twice
        ({"max_steps": True}, "max_steps"),
        ({"max_steps": "3"}, "max_steps"),
        ({"conditions": []}, "conditions must be one or more"),
        ({"weights": (1.0, 0.0, 0.0)}, "takes none"),  # a baseline ignored them
        # The rough condition's scene replaced the caller's model without a word.
        ({"env_kwargs": {"xml_file": "scene.xml"}}, "condition 'rough_0.03' sets xml_file"),
        # These failed only once every episode had run (printing the report), deep inside contextlib, or never.
        ({"conditions": [Condition(3, "")]}, "a condition's name must be a non-empty string"),
        ({"conditions": [Condition("", "")]}, "a condition's name must be a non-empty string"),
        ({"conditions": [Condition("a", None)]}, "and its description a string"),
        ({"conditions": [Condition("a", "", env_kwargs=[("frame_skip", 5)])]}, "condition 'a''s env_kwargs must be a"),
        ({"conditions": [Condition("push", "", wrap=lambda env: None)]}, "its wrap returned None, not an environment"),
        # An EnvSpec or a Path ran every episode, and the report then failed to save.
        ({"env_id": gym.spec("bh-dyn-v0")}, "env_id must be the id of a registered environment, a str"),
        ({"env_id": None}, "env_id must be the id"),  # an AttributeError before
        ({"policy_name": Path("models/sac.zip")}, "policy_name must be a str"),
    ],
)
def test_evaluate_refuses_what_it_would_silently_change(arguments, message):
    """Arguments evaluate() used to truncate, count twice, ignore or override are named instead."""
    with pytest.raises(ValueError, match=message):
        evaluate(BASELINES["zero"], **{"max_steps": 5, **arguments})


def test_a_baseline_factory_is_named():
    """zero_policy and its kin build a policy for an env; given as the policy, they failed at the first step."""
    from bh_dyn_env.evaluation import hold_policy, random_policy, zero_policy

    for factory, name in ((zero_policy, "zero"), (random_policy, "random"), (hold_policy, "hold")):
        with pytest.raises(ValueError, match=rf"{factory.__name__} builds a policy for an env: .*\['{name}'\]"):
            evaluate(factory, conditions=default_conditions()[:1], seeds=(0,), max_steps=5)


def test_the_report_records_weights_and_env_kwargs(tmp_path):
    """Reports of one agent under other weights or env keywords tell themselves apart, in Python and JSON; a
    keyword JSON cannot hold is written as its repr."""
    gait = GaitParameters(step_length=0.3)
    report = evaluate(
        WeightedAgent(), env_id="mo-bh-dyn-v0", conditions=default_conditions()[:1], seeds=(0,), max_steps=5,
        weights=np.array([0.8, 0.1, 0.1]), env_kwargs={"use_reference": False, "gait": gait},
    )  # fmt: skip
    assert report.weights == (0.8, 0.1, 0.1) and report.env_kwargs == {"use_reference": False, "gait": gait}
    saved = json.loads(report.save_json(tmp_path / "r.json").read_text())
    assert saved["weights"] == [0.8, 0.1, 0.1] and saved["env_kwargs"] == {"use_reference": False, "gait": repr(gait)}
    plain = evaluate(BASELINES["zero"], conditions=default_conditions()[:1], seeds=(0,), max_steps=5)
    assert plain.to_dict()["weights"] is None and plain.to_dict()["env_kwargs"] == {}


def test_evaluate_checks_every_condition_before_any_episode():
    """A condition that cannot run on the env (the biped's rough scene on the humanoid) is named before the
    first condition's episodes: they ran, and were lost, before."""
    actions = []
    policy = lambda obs: actions.append(obs) or np.zeros(17, dtype=np.float32)  # noqa: E731
    unpushed = [c for c in default_conditions("bh-dyn-v0") if not c.name.startswith("push")]  # no kick in 5 steps
    with pytest.raises(ValueError, match="condition 'rough_0.03' cannot run on 'humanoid-lipm-v0'.*scene_rough.xml"):
        evaluate(policy, env_id="humanoid-lipm-v0", conditions=unpushed, seeds=(0,), max_steps=5)
    assert actions == []


class WeightedAgent:
    """morl-baselines' evaluation interface, eval(obs, w), recording the weights it is given."""

    def __init__(self):
        self.weights = []

    def eval(self, obs, w):
        self.weights.append(w)
        return np.zeros(14, dtype=np.float32)


@pytest.mark.parametrize(
    "weights",
    [[np.nan] * 3, [1.0], [-1.0, 0.0, 2.0], [0.0, 0.0, 0.0], 1.0, "abc", [True, False, False], [[0.5, 0.5, 0.0]],
     [1e39, 1.0, 1.0], [1e-46] * 3],
)  # fmt: skip
def test_evaluate_refuses_weights_the_agent_cannot_use(weights):
    """Weights must be one finite non-negative number per objective, not all zero, as the float32 numbers the
    agent is given: they reached the agent as given before (a NaN, a wrong length, a scalar, 1e39 as inf, 1e-46
    as 0, a masked entry as its hidden value), or failed in NumPy without naming weights. An agent of another
    number of objectives is named as such, not as bad weights."""
    agent = WeightedAgent()
    with pytest.raises(ValueError, match="weights must be 3 finite non-negative numbers, not all zero"):
        evaluate(agent, env_id="mo-bh-dyn-v0", weights=weights, conditions=default_conditions()[:1], max_steps=5)
    assert agent.weights == []
    evaluate(agent, env_id="mo-bh-dyn-v0", weights=(0.2, 0.3, 0.5), conditions=default_conditions()[:1], seeds=(0,),
             max_steps=3)  # fmt: skip
    assert len(agent.weights) == 3 and all(w.tolist() == pytest.approx([0.2, 0.3, 0.5]) for w in agent.weights)
    with pytest.raises(ValueError, match="env_kwargs must be a mapping"):
        evaluate(agent, env_id="mo-bh-dyn-v0", weights=(1, 0, 0), env_kwargs=[("use_reference", False)])
    masked = np.ma.masked_equal([1.0, 0.0, 2.0], 2.0)
    with pytest.raises(ValueError, match="weights has masked entries"):  # the hidden 2.0 reached the agent
        evaluate(agent, env_id="mo-bh-dyn-v0", weights=masked, conditions=default_conditions()[:1], max_steps=5)
    agent.reward_dim = 2  # an agent of another environment, with valid weights for this one
    with pytest.raises(ValueError, match="the policy has 2 objectives .reward_dim., 'mo-bh-dyn-v0' 3: was it trained"):
        evaluate(agent, env_id="mo-bh-dyn-v0", weights=(1, 0, 0), conditions=default_conditions()[:1], max_steps=5)
    del agent.reward_dim
    assert len(agent.weights) == 3
    torch = pytest.importorskip("torch")  # any array-like is taken, as NumPy takes it
    evaluate(agent, env_id="mo-bh-dyn-v0", weights=torch.tensor([0.0, 1.0, 0.0]), conditions=default_conditions()[:1],
             seeds=(0,), max_steps=1)  # fmt: skip
    assert agent.weights[-1].tolist() == [0.0, 1.0, 0.0]


def test_evaluate_takes_a_condition_keyword_of_the_same_value():
    """Only a different value clashes: the rough scene given for every condition is the rough condition's own."""
    rough = [c for c in default_conditions() if c.name.startswith("rough")]
    report = evaluate(BASELINES["zero"], conditions=rough, seeds=iter([0]), max_steps=3,
                      env_kwargs={"xml_file": "scene_rough.xml"})  # fmt: skip
    assert [c.name for c in report.conditions] == ["rough_0.03"] and report.seeds == (0,)


def test_evaluation_command_checks_the_output_folder_first(tmp_path, capsys):
    """--out naming a file, or a folder under one, stops the command before any episode runs (not after them)."""
    (tmp_path / "results").write_text("taken")
    for out in (tmp_path / "results", tmp_path / "results" / "sub"):
        with pytest.raises(SystemExit) as stopped:
            evaluation_main(["--out", str(out), "--seeds", "1", "--max-steps", "5"])
        assert stopped.value.code == 2 and f"--out {out} cannot be a folder" in capsys.readouterr().err


@pytest.mark.parametrize(
    "arguments, message",
    [
        (["--env", "no-such-env-v0"], "cannot make --env 'no-such-env-v0'"),  # a NameNotFound traceback before
        (["--env-kwargs", '{"foo": 1}'], "cannot make --env 'bh-dyn-v0' with --env-kwargs {\"foo\": 1}"),
        (["--algo", "ppo2", "--policy", __file__], "--algo 'ppo2' is neither capql nor a Stable-Baselines3 algorithm"),
        (["--policy", __file__], "is not a SAC model"),  # not a zip file: SB3's ValueError traceback before
        (["--env-kwargs", '{"max_episode_steps": 5}'], "must not set max_episode_steps"),
        (["--env", "Humanoid-v5"], "'Humanoid-v5' is not an environment of bh_dyn_env"),  # after --out was made
        (["--algo", "td3"], "--algo 'td3' was given, but the baseline 'zero' is no saved model"),  # ignored before
    ],
)
def test_evaluation_command_names_bad_options(arguments, message, tmp_path, capsys):
    """A bad environment, keyword, algorithm or model file ends with status 2 and a message, not a traceback,
    before --out is made."""
    with pytest.raises(SystemExit) as stopped:
        evaluation_main([*arguments, "--seeds", "1", "--max-steps", "5", "--out", str(tmp_path / "out")])
    assert stopped.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.skipif(not Path("/sys/kernel").is_dir(), reason="Linux's /sys is a folder nobody can write into")
def test_evaluation_command_checks_the_output_folder_can_be_written(tmp_path, capsys):
    """An --out that exists but cannot be written into, or one that cannot be made, stops the command before any
    episode; so does a folder in --out where a result file would go. All ran their episodes, then failed."""
    for out, problem in (("/sys", "cannot be written to"), ("/sys/bh_dyn_env_results", "cannot be written to")):
        with pytest.raises(SystemExit) as stopped:
            evaluation_main(["--out", out, "--seeds", "1", "--max-steps", "5"])
        assert stopped.value.code == 2 and f"--out {out} {problem}" in capsys.readouterr().err
    (tmp_path / "robustness.json").mkdir()
    with pytest.raises(SystemExit) as stopped:
        evaluation_main(["--out", str(tmp_path), "--overwrite", "--seeds", "1", "--max-steps", "5"])
    assert stopped.value.code == 2 and "holds a folder named robustness.json" in capsys.readouterr().err


def test_evaluation_command_names_a_model_of_another_observation(tmp_path, capsys):
    """A model trained with other env keywords (here without cinert) is named before --out is made; its
    predictions failed in the first episode before."""
    from stable_baselines3 import SAC

    SAC("MlpPolicy", gym.make("bh-dyn-v0", include_cinert_in_observation=False), device="cpu").save(tmp_path / "m")
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as stopped:
        evaluation_main(["--policy", str(tmp_path / "m.zip"), "--seeds", "1", "--max-steps", "5", "--out", str(out)])
    error = " ".join(capsys.readouterr().err.split())
    assert stopped.value.code == 2 and "observation_space has shape (275,), 'bh-dyn-v0''s (455,)" in error
    assert not out.exists()


def test_evaluation_command_names_a_zip_that_is_no_sb3_model(tmp_path, capsys):
    """A zip without SB3's data, such as the torch.save archive of a CAPQL checkpoint, is named with the way
    to evaluate CAPQL; SB3's loader fails an assert on it (a traceback before)."""
    torch = pytest.importorskip("torch")
    checkpoint = tmp_path / "capql.tar"
    torch.save({"actor_state_dict": {}}, checkpoint)
    with pytest.raises(SystemExit) as stopped:
        evaluation_main(["--policy", str(checkpoint), "--seeds", "1", "--max-steps", "5", "--out", str(tmp_path / "o")])
    error = " ".join(capsys.readouterr().err.split())
    assert stopped.value.code == 2 and f"{checkpoint} is not a SAC model" in error
    assert "A CAPQL checkpoint takes --algo capql --weights ... and a multi-objective --env" in error


def save_capql(directory: Path, replay_memory: bool = False, **env_kwargs) -> tuple[object, Path]:
    """An untrained morl-baselines CAPQL agent of small, unequal layers, saved as the benchmarks save it (without
    its replay memory) or, with ``replay_memory``, as CAPQL.save does by default."""
    import mo_gymnasium as mo_gym
    from morl_baselines.multi_policy.capql.capql import CAPQL

    agent = CAPQL(mo_gym.make("mo-bh-dyn-v0", **env_kwargs), net_arch=[24, 16], log=False, seed=0, device="cpu")
    agent.save(save_dir=str(directory), filename="capql", save_replay_buffer=replay_memory)
    return agent, directory / "capql.tar"


def test_evaluation_command_evaluates_a_capql_checkpoint(tmp_path):
    """A CAPQL checkpoint with --algo capql and --weights gives the report that evaluate() gives for the agent
    that saved it with those weights scaled to sum to 1 (its layer widths read from the checkpoint); other
    weights give another."""
    agent, checkpoint = save_capql(tmp_path / "run")
    common = ["--env", "mo-bh-dyn-v0", "--seeds", "2", "--max-steps", "30", "--conditions", "nominal", "mass_1.2"]
    report = evaluation_main(["--policy", str(checkpoint), "--algo", "CAPQL", "--weights", "2", "3", "5",
                              *common, "--out", str(tmp_path / "out")])  # fmt: skip
    conditions = [c for c in default_conditions("mo-bh-dyn-v0") if c.name in ("nominal", "mass_1.2")]
    direct = evaluate(agent, "mo-bh-dyn-v0", conditions, (0, 1), 30, weights=(0.2, 0.3, 0.5))
    assert report.to_dict() == direct.to_dict() and report.to_dict()["policy"] == "CAPQL"
    other = evaluate(agent, "mo-bh-dyn-v0", conditions, (0, 1), 30, weights=(1.0, 0.0, 0.0))
    assert other.to_dict()["conditions"] != report.to_dict()["conditions"]
    assert json.loads((tmp_path / "out" / "robustness.json").read_text()) == json.loads(json.dumps(report.to_dict()))


@pytest.mark.parametrize(
    "arguments, message",
    [
        (["--algo", "capql", "--env", "mo-bh-dyn-v0"], "--algo capql needs --weights, one per objective"),
        (["--policy", "zero", "--weights", "1", "0", "0"], "only a CAPQL checkpoint (--algo capql) takes them"),
        (["--algo", "capql", "--weights", "1"], "--algo capql needs a multi-objective environment (an mo- id)"),
        (["--algo", "capql", "--weights", "1", "0", "--env", "mo-bh-dyn-v0"], "--weights must be 3 finite"),
        (["--algo", "capql", "--weights", "0", "0", "0", "--env", "mo-bh-dyn-v0"], "--weights must be 3 finite"),
        (["--algo", "capql", "--weights", "1", "nan", "0", "--env", "mo-bh-dyn-v0"], "--weights must be 3 finite"),
        (
            [
                "--algo",
                "capql",
                "--weights",
                "1",
                "0",
                "0",
                "--env",
                "mo-bh-dyn-v0",
                "--env-kwargs",
                '{"include_cinert_in_observation": false}',
            ],
            "holds a CAPQL policy for other spaces",
        ),
    ],
)
def test_evaluation_command_names_bad_capql_options(arguments, message, tmp_path, capsys):
    """Missing or stray weights, a scalar env, weights of another count, and a checkpoint of another observation
    end with status 2 and a message, before --out is made."""
    _, checkpoint = save_capql(tmp_path / "run")
    arguments = ["--policy", str(checkpoint), *arguments] if "--policy" not in arguments else arguments
    with pytest.raises(SystemExit) as stopped:
        evaluation_main([*arguments, "--seeds", "1", "--max-steps", "5", "--out", str(tmp_path / "out")])
    assert stopped.value.code == 2 and message in " ".join(capsys.readouterr().err.split())
    assert not (tmp_path / "out").exists()


def test_evaluation_command_names_a_file_that_is_no_capql_checkpoint(tmp_path, capsys):
    """Files torch cannot read (text, empty, truncated, an SB3 model) and torch files without CAPQL's policy (a
    tensor, a policy of missing entries, hidden layers that do not chain, integer weights) are named as no CAPQL
    checkpoint, a policy with a NaN weight as such, before --out is made; a checkpoint with its replay memory is
    named with the ways to evaluate it. They gave tracebacks, policies of no units, an allocation of networks
    10^9 units wide, NaN actions at the first step, or read the whole memory into RAM before."""
    import torch
    from stable_baselines3 import SAC

    _, checkpoint = save_capql(tmp_path / "run")
    SAC("MlpPolicy", gym.make("mo-bh-dyn-v0"), device="cpu").save(tmp_path / "sac.zip")
    files = {
        "text.py": Path(__file__).read_bytes(),
        "empty.tar": b"",
        "truncated.tar": checkpoint.read_bytes()[:5000],
        "sac.zip": (tmp_path / "sac.zip").read_bytes(),
    }
    for name, content in files.items():
        (tmp_path / name).write_bytes(content)
    inputs = 455 + 3  # the observation and the weights
    policies = {
        "tensor.tar": torch.zeros(3),
        "missing.tar": {"policy_state_dict": {"latent_pi.0.weight": torch.zeros(16, inputs)}},
        "no_width.tar": {"policy_state_dict": {"latent_pi.0.weight": torch.zeros(0, inputs)}},
        # 10^9 units from a file of a few hundred bytes: CAPQL's networks of that width failed to allocate
        "unchained.tar": {"policy_state_dict": {"latent_pi.0.weight": torch.zeros(16, inputs),
                                                "latent_pi.2.weight": torch.zeros(10**9, 0)}},
        "integer.tar": {"policy_state_dict": {"latent_pi.0.weight": torch.zeros(16, inputs, dtype=torch.int32)}},
    }  # fmt: skip
    for name, content in policies.items():
        torch.save(content, tmp_path / name)
    out = tmp_path / "out"
    options = ["--algo", "capql", "--weights", "1", "0", "0", "--env", "mo-bh-dyn-v0", "--out", str(out)]
    errors = {}
    for name in [*files, *policies]:
        with pytest.raises(SystemExit) as stopped:
            evaluation_main(["--policy", str(tmp_path / name), *options, "--seeds", "1", "--max-steps", "5"])
        errors[name] = " ".join(capsys.readouterr().err.split())
        assert stopped.value.code == 2 and f"{tmp_path / name} is not a CAPQL checkpoint" in errors[name], name
    assert "it is no archive of torch.save" in errors["truncated.tar"] and "torch cannot read it" in errors["sac.zip"]
    assert "holds no policy network" in errors["tensor.tar"]
    assert "its policy lacks [" in errors["missing.tar"] and "'latent_pi.0.bias'" in errors["missing.tar"]
    assert "'latent_pi.0.weight'" not in errors["missing.tar"] and "which CAPQL's has not" not in errors["missing.tar"]
    assert "(0, 458)] do not chain" in errors["no_width.tar"]
    assert "(1000000000, 0)] do not chain" in errors["unchained.tar"]
    assert "'latent_pi.0.weight' is no dense floating-point tensor" in errors["integer.tar"]
    broken = torch.load(checkpoint, weights_only=True)
    broken["policy_state_dict"]["mean.weight"][0, 0] = float("nan")  # refused here, not at the first step
    torch.save(broken, tmp_path / "nan.tar")
    with pytest.raises(SystemExit) as stopped:
        evaluation_main(["--policy", str(tmp_path / "nan.tar"), *options, "--seeds", "1", "--max-steps", "5"])
    assert stopped.value.code == 2 and "NaN or infinite weights in 'mean.weight'" in capsys.readouterr().err
    _, with_memory = save_capql(tmp_path / "memory", replay_memory=True)
    with pytest.raises(SystemExit) as stopped:
        evaluation_main(["--policy", str(with_memory), *options, "--seeds", "1", "--max-steps", "5"])
    error = " ".join(capsys.readouterr().err.split())
    assert stopped.value.code == 2 and "holds Python objects beside its tensors" in error
    assert "save_replay_buffer=False" in error and "evaluate(agent, weights=...) with weights that sum to 1" in error
    with pytest.raises(SystemExit) as stopped:  # weights for an SB3 model: refused, not ignored
        evaluation_main(["--policy", str(tmp_path / "sac.zip"), "--weights", "1", "0", "0", "--env", "mo-bh-dyn-v0",
                         "--seeds", "1", "--max-steps", "5", "--out", str(out)])  # fmt: skip
    assert stopped.value.code == 2 and "only a CAPQL checkpoint (--algo capql) takes them" in capsys.readouterr().err
    assert not out.exists()


def test_evaluation_command_names_an_mo_gymnasium_id_as_not_measurable(tmp_path):
    """MO-Gymnasium's ids, which the robustness guide names, are known to a fresh interpreter's evaluation command:
    it said mo-humanoid-v4 "doesn't exist" (MO-Gymnasium was never imported), not why it cannot be measured."""
    command = [sys.executable, "-m", "bh_dyn_env.evaluation", "--policy", "hold", "--env", "mo-humanoid-v4"]
    result = subprocess.run([*command, "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert result.returncode == 2
    assert "'mo-humanoid-v4' is not an environment of bh_dyn_env" in result.stderr
    assert "doesn't exist" not in result.stderr


def test_evaluation_command(tmp_path):
    """`python -m bh_dyn_env.evaluation` writes the JSON and the plot and prints the table."""
    out = tmp_path / "rob"
    cmd = [sys.executable, "-m", "bh_dyn_env.evaluation", "--policy", "zero", "--seeds", "1", "--max-steps", "50"]
    result = subprocess.run(
        [*cmd, "--conditions", "nominal", "mass_1.2", "--out", str(out)], capture_output=True, text=True, check=True
    )
    assert "mass_1.2" in result.stdout
    data = json.loads((out / "robustness.json").read_text())
    assert set(data["conditions"]) == {"nominal", "mass_1.2"}
    assert (out / "robustness.png").is_file()


def test_evaluation_command_env_kwargs(tmp_path, capsys):
    """--env-kwargs makes the environments as given (here a health range no posture meets); bad JSON is named."""
    common = [
        "--policy",
        "hold",
        "--seeds",
        "1",
        "--max-steps",
        "20",
        "--conditions",
        "nominal",
        "--out",
        str(tmp_path),
        "--overwrite",
    ]
    assert evaluation_main(common).conditions[0].summary()["survival_rate"] == 1.0
    with pytest.warns(UserWarning, match="healthy_z_range"):  # the env says why the robot never survives
        report = evaluation_main([*common, "--env-kwargs", '{"healthy_z_range": [2.0, 3.0]}'])
    assert report.conditions[0].summary()["survival_rate"] == 0.0
    for bad, problem in (("{use_reference: false}", "not JSON"), ("[1, 2]", "must be a JSON object")):
        with pytest.raises(SystemExit) as stopped:
            evaluation_main([*common, "--env-kwargs", bad])
        assert stopped.value.code == 2 and problem in capsys.readouterr().err
    for option in ("--seeds", "--max-steps"):
        with pytest.raises(SystemExit) as stopped:
            evaluation_main([*common, option, "0"])
        assert stopped.value.code == 2 and f"{option} must be a positive integer" in capsys.readouterr().err


def test_evaluation_command_keeps_an_earlier_evaluation(tmp_path, capsys):
    """A second evaluation into the same --out stops before its episodes and leaves the first results as they
    were; --overwrite replaces them, and a run without matplotlib leaves no plot of the earlier results."""
    out = tmp_path / "rob"
    first = ["--policy", "zero", "--seeds", "1", "--max-steps", "20", "--conditions", "nominal", "--out", str(out)]
    evaluation_main(first)
    written = (out / "robustness.json").read_text()
    second = [*first[:7], "nominal", "mass_1.2", "--out", str(out)]
    with pytest.raises(SystemExit) as stopped:
        evaluation_main(second)
    error = " ".join(capsys.readouterr().err.split())
    assert stopped.value.code == 2 and "holds robustness.json and robustness.png of an earlier evaluation" in error
    assert (out / "robustness.json").read_text() == written
    evaluation_main([*second, "--overwrite"])
    assert set(json.loads((out / "robustness.json").read_text())["conditions"]) == {"nominal", "mass_1.2"}
    with pytest.MonkeyPatch.context() as patch:
        patch.setitem(sys.modules, "matplotlib", None)
        report = evaluation_main([*first, "--overwrite"])
    assert json.loads((out / "robustness.json").read_text()) == json.loads(json.dumps(report.to_dict()))
    assert not (out / "robustness.png").exists()


def test_evaluation_command_names_a_model_of_another_algorithm(tmp_path, capsys):
    """A saved SAC model loaded with --algo td3 ends with status 2 and a message that points at --algo."""
    from stable_baselines3 import SAC

    SAC("MlpPolicy", gym.make("bh-dyn-v0"), device="cpu").save(tmp_path / "sac.zip")
    with pytest.raises(SystemExit) as stopped:
        evaluation_main(["--policy", str(tmp_path / "sac.zip"), "--algo", "td3", "--seeds", "1", "--max-steps", "5",
                         "--out", str(tmp_path)])  # fmt: skip
    assert stopped.value.code == 2 and "(is --algo right?)" in capsys.readouterr().err


def test_evaluation_command_without_matplotlib(tmp_path, monkeypatch, capsys):
    """Without matplotlib (the environments' own install) the command still prints and saves the results."""
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # makes `import matplotlib` raise ImportError
    out = tmp_path / "rob"
    report = evaluation_main(["--policy", "zero", "--seeds", "1", "--max-steps", "20", "--conditions", "nominal",
                              "--out", str(out)])  # fmt: skip
    printed = capsys.readouterr().out
    assert "nominal" in printed and "pip install 'bh-dyn-env[train]'" in printed
    assert json.loads((out / "robustness.json").read_text()) == json.loads(json.dumps(report.to_dict()))
    assert not (out / "robustness.png").exists()
