"""Registry-driven checks of every environment the package registers."""

from __future__ import annotations

import copy
import pickle
import shutil
import subprocess
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import mo_gymnasium as mo_gym
import mujoco
import numpy as np
import pytest
from gymnasium.envs.registration import load_env_creator
from gymnasium.utils.env_checker import check_env
from mo_gymnasium.wrappers import LinearReward
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from bh_dyn_env import ENV_IDS

MO_IDS = [env_id for env_id in ENV_IDS if env_id.startswith("mo-")]
REWARD_TERMS = ("reward_forward", "reward_survive", "reward_robustness", "reward_efficiency", "reward_ctrl")


@dataclass(frozen=True)
class EnvFacts:
    """What a registered id must give, written down here so that the tests check it."""

    episode_steps: int
    observation_size: int
    action_size: int
    first_observed_body: int  # cinert, cvel and cfrc_ext rows are observed from this body on
    first_observed_dof: int  # qfrc_actuator from this dof on
    healthy_z_range: tuple[float, float]  # the card's default
    # The card's figures as written (their digits are their precision): mass, and the home posture.
    mass_kg: str
    home_com_height: str
    home_knee_bend: str  # rad, both knees
    home_root_height: str | None  # where the card gives it


BH = EnvFacts(
    episode_steps=3000,
    observation_size=455,
    action_size=14,
    first_observed_body=0,
    first_observed_dof=0,
    healthy_z_range=(0.8, 1.5),
    mass_kg="33.1",
    home_com_height="0.86",
    home_knee_bend="0.38",
    home_root_height=None,
)
# Gymnasium's Humanoid-v5 limit, observation, actions and healthy torso heights.
HUMANOID = EnvFacts(
    episode_steps=1000,
    observation_size=348,
    action_size=17,
    first_observed_body=1,
    first_observed_dof=6,
    healthy_z_range=(1.0, 2.0),
    mass_kg="42.1",
    home_com_height="0.832",
    home_knee_bend="0.3",
    home_root_height="1.283",
)
FACTS = {"bh-dyn-v0": BH, "mo-bh-dyn-v0": BH, "humanoid-lipm-v0": HUMANOID, "mo-humanoid-lipm-v0": HUMANOID}
# Each multi-objective id and its single-objective twin.
SCALAR_TWIN = {"mo-bh-dyn-v0": "bh-dyn-v0", "mo-humanoid-lipm-v0": "humanoid-lipm-v0"}


def make(env_id: str, **kwargs) -> gym.Env:
    """gym.make, without Gymnasium's scalar-reward checker for multi-objective ids."""
    return mo_gym.make(env_id, **kwargs) if env_id in MO_IDS else gym.make(env_id, **kwargs)


def rollout(env: gym.Env, seed: int, steps: int, action_seed: int = 0):
    """Observations, rewards, terminations and infos of a seeded random-action rollout."""
    rng = np.random.default_rng(action_seed)
    obs, info = env.reset(seed=seed)
    out = [(obs, None, False, info)]
    for _ in range(steps):
        action = rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        out.append((obs, reward, terminated, info))
        if terminated or truncated:
            obs, info = env.reset()
    return out


def test_every_id_has_facts():
    """ENV_IDS is every id the package registers; the tests know its facts, and every MO id has its scalar twin."""
    registered = {env_id for env_id, spec in gym.registry.items() if str(spec.entry_point).startswith("bh_dyn_env.")}
    assert registered == set(ENV_IDS)
    assert set(FACTS) == set(ENV_IDS)
    assert set(SCALAR_TWIN) == set(MO_IDS) and set(SCALAR_TWIN.values()) <= set(ENV_IDS)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_registered_with_time_limit(env_id):
    """Each id is registered with its episode limit: the paper's 3000 steps, Humanoid-v5's 1000."""
    assert gym.spec(env_id).max_episode_steps == FACTS[env_id].episode_steps


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_env_checker(env_id):
    """Gymnasium's env checker passes (MO envs through LinearReward, as MO-Gymnasium tests)."""
    env = make(env_id)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*Box observation space (minimum|maximum) value.*")
        warnings.filterwarnings("ignore", message=".*different from the unwrapped version.*")
        check_env(LinearReward(env) if env_id in MO_IDS else env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", [env_id for env_id in ENV_IDS if env_id not in MO_IDS])
def test_sb3_env_checker(env_id):
    """Stable-Baselines3's env checker passes without warnings (but Humanoid-v5's unnormalized actions)."""
    env = make(env_id)
    space = env.action_space
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        if not (np.all(space.low == -1) and np.all(space.high == 1)):
            warnings.filterwarnings("ignore", message="We recommend you to use a symmetric and normalized Box")
        sb3_check_env(env.unwrapped, warn=True)
    env.close()


@pytest.mark.parametrize("env_id", MO_IDS)
def test_reward_space(env_id):
    """reward_space and reward_dim live on the unwrapped env and contain every reward."""
    env = make(env_id)
    base = env.unwrapped
    assert base.reward_dim == base.reward_space.shape[0] == 3
    for _, reward, _, _ in rollout(env, seed=1, steps=60)[1:]:
        assert reward.shape == (3,) and reward.dtype == np.float32
        assert base.reward_space.contains(reward)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pickle_round_trip(env_id):
    """A pickled env restores with the same arguments and reproduces the same rollout."""
    env = make(env_id, **WEIGHTS, include_cinert_in_observation=False)
    clone = pickle.loads(pickle.dumps(env))
    assert clone.observation_space == env.observation_space != make(env_id).observation_space
    steps = list(zip(rollout(env, 3, 20), rollout(clone, 3, 20), strict=True))
    for (o1, r1, _, _), (o2, r2, _, _) in steps:
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
    _, (_, _, _, clone_info) = steps[1]  # the clone's first step
    assert clone_info["reward_survive"] == WEIGHTS["healthy_reward"]  # the clone's own weight, not the default
    env.close()
    clone.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_copies_keep_the_arguments_as_given(env_id):
    """A pickled or deep-copied env is built from the arguments as they were at construction, and the
    renderer from the camera settings as they were: the user's dicts and lists changed later reach none."""
    gait, z_range, camera = {"step_length": 0.3}, [0.5, 2.5], {"distance": 2.0}
    env = make(env_id, gait=gait, healthy_z_range=z_range)
    rendered = make(env_id, render_mode="rgb_array", width=32, height=24, camera_id=-1, default_camera_config=camera)
    gait["step_length"] = 0.1
    z_range.reverse()  # (2.5, 0.5) would be refused
    camera["distance"] = 50.0
    for clone in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        assert clone.unwrapped.gait.step_length == 0.3
    rendered.reset(seed=0)
    rendered.render()
    assert rendered.unwrapped.mujoco_renderer.viewer.cam.distance == 2.0
    rendered.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_seeded_determinism(env_id):
    """Same seed and actions give identical rollouts; another seed gives another start."""
    first = rollout(make(env_id), seed=7, steps=40)
    second = rollout(make(env_id), seed=7, steps=40)
    for (o1, r1, t1, i1), (o2, r2, t2, i2) in zip(first, second, strict=True):
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        assert t1 == t2
        for key in REWARD_TERMS:
            assert i1.get(key) == i2.get(key)
    other = rollout(make(env_id), seed=8, steps=0)
    assert not np.array_equal(first[0][0], other[0][0])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_reward_decomposition(env_id):
    """The reward is exactly the documented combination of the reward_* terms in info."""
    env = make(env_id)
    for _, reward, _, info in rollout(env, seed=2, steps=80)[1:]:
        terms = {key: info[key] for key in REWARD_TERMS}
        if env_id in MO_IDS:
            shared = (terms["reward_survive"] + terms["reward_ctrl"]) / 3
            expected = np.array(
                [terms["reward_forward"], terms["reward_robustness"], terms["reward_efficiency"]], dtype=np.float32
            ) + np.float32(shared)
            np.testing.assert_array_equal(reward, expected)
        else:
            assert reward == pytest.approx(sum(terms.values()), rel=1e-12, abs=1e-12)
    env.close()


WEIGHTS = {
    "forward_reward_weight": 3.0, "healthy_reward": 2.0, "robustness_reward_weight": 7.0, "com_tracking_weight": 0.5,
    "feet_tracking_weight": 0.3, "joint_tracking_weight": 0.2, "efficiency_reward_weight": 1.5,
    "ctrl_cost_weight": 0.05, "efficiency_epsilon": 0.01,
}  # fmt: skip


def foot_positions(model: mujoco.MjModel, data: mujoco.MjData, names: tuple[str, str]) -> np.ndarray:
    """The foot frames' positions: the sole sites of the BH biped, the foot spheres' centres of the humanoid."""
    sites = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name) for name in names]
    return np.array([data.site(n).xpos if s >= 0 else data.geom(n).xpos for n, s in zip(names, sites, strict=True)])


def whole_body_com(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    mass = model.body_mass[1:, None]
    return (mass * data.xipos[1:]).sum(axis=0) / mass.sum()


@pytest.mark.parametrize("efficiency_form", ["bounded", "paper"])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_reward_terms_follow_the_card(env_id, efficiency_form):
    """Each reward_* term, recomputed from MjData, the reference and the card's formulas, matches info, and so do
    the CoM, position and velocity entries."""
    w = WEIGHTS
    env = make(env_id, efficiency_form=efficiency_form, **w)
    base = env.unwrapped
    model, data, dt = base.model, base.data, base.dt
    forward = np.array(base.biped_spec.forward)
    robot_weight = model.body_mass[1:].sum() * np.linalg.norm(model.opt.gravity)
    joints = [model.joint(name).qposadr[0] for name in base.tracked_joints]
    low, high = FACTS[env_id].healthy_z_range
    env.reset(seed=3)
    rng = np.random.default_rng(3)
    for k in range(1, 31):
        com_before = whole_body_com(model, data)
        action = rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32)
        _, _, terminated, _, info = env.step(action)
        com = whole_body_com(model, data)
        dx, dy, _ = displacement = com - com_before
        feet = foot_positions(model, data, base.biped_spec.feet)
        power = np.sum(np.abs(data.qfrc_actuator * data.qvel))
        squared_errors = (
            np.sum((com - base.reference.com[k]) ** 2),
            np.sum((feet - base.reference.feet[k]) ** 2),
            np.sum((data.qpos[joints] - base.reference.qpos[k, joints]) ** 2),
        )
        tracking = np.dot(
            (w["com_tracking_weight"], w["feet_tracking_weight"], w["joint_tracking_weight"]), squared_errors
        )
        if efficiency_form == "bounded":
            transport = robot_weight * np.hypot(dx, dy)
            efficiency = w["efficiency_reward_weight"] * transport / (transport + power * dt + w["efficiency_epsilon"])
        else:
            efficiency = w["efficiency_reward_weight"] * (dx * dx + dy * dy) / (power + w["efficiency_epsilon"])
        expected = {
            "reward_forward": w["forward_reward_weight"] * displacement.dot(forward) / dt,
            "reward_survive": w["healthy_reward"] if low < data.qpos[2] < high else 0.0,
            "reward_robustness": -0.5 * w["robustness_reward_weight"] * tracking,
            "reward_efficiency": efficiency,
            "reward_ctrl": -w["ctrl_cost_weight"]
            * np.sum(np.clip(action.astype(float), base.action_space.low, base.action_space.high) ** 2),
            "mechanical_energy": power * dt,
        }
        for key, value in expected.items():
            assert info[key] == pytest.approx(value, rel=1e-9, abs=1e-12), (key, k)
        np.testing.assert_allclose(info["tracking_error"], squared_errors, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(info["com"], com, rtol=0, atol=1e-12)
        assert (info["x_position"], info["y_position"]) == (data.qpos[0], data.qpos[1])
        assert (info["x_velocity"], info["y_velocity"]) == pytest.approx((dx / dt, dy / dt), rel=1e-9, abs=1e-12)
        if terminated:
            break
    assert k >= 10 and info["reward_survive"] == (0.0 if terminated else w["healthy_reward"])
    env.close()


@pytest.mark.parametrize("mo_id", MO_IDS)
def test_scalar_is_unit_scalarization_of_vector(mo_id):
    """The scalar twin's reward equals LinearReward(MO env, weight=[1, 1, 1])."""
    scalar = rollout(gym.make(SCALAR_TWIN[mo_id]), seed=4, steps=60)
    vector = rollout(LinearReward(mo_gym.make(mo_id), weight=np.ones(3)), seed=4, steps=60)
    for (_, r_scalar, _, _), (_, r_vector, _, _) in zip(scalar[1:], vector[1:], strict=True):
        assert r_vector == pytest.approx(r_scalar, rel=1e-5, abs=1e-4)


@pytest.mark.parametrize("use_reference", [True, False])
@pytest.mark.parametrize("mo_id", MO_IDS)
def test_vector_reward_follows_the_card(mo_id, use_reference):
    """Objective 0 is forward progress, 1 robustness, 2 efficiency, each with a third of survival and control;
    without the reference the robustness objective is that third alone."""
    steps = rollout(mo_gym.make(mo_id, use_reference=use_reference), seed=2, steps=40)[1:]
    for _, reward, _, info in steps:
        shared = (info["reward_survive"] + info["reward_ctrl"]) / 3
        own = info["reward_forward"], info["reward_robustness"], info["reward_efficiency"]
        np.testing.assert_allclose(reward, np.add(own, shared), rtol=1e-6, atol=1e-6)
        if not use_reference:
            assert info["reward_robustness"] == 0.0
    assert any(abs(info["reward_forward"] - info["reward_efficiency"]) > 1e-3 for *_, info in steps)  # swaps show


def observed_fields(base: gym.Env, first_body: int = 0, first_dof: int = 0) -> dict[str, np.ndarray]:
    """The MuJoCo fields the observation may hold, in its order, as they are at reset."""
    d, b, v = base.data, first_body, first_dof
    phase = base.reference.phase(np.arange(1))[0]
    return {
        "qpos": d.qpos[base.observation_structure["skipped_qpos"] :],
        "qvel": d.qvel,
        "cinert": d.cinert[b:].ravel(),
        "cvel": d.cvel[b:].ravel(),
        "qfrc_actuator": d.qfrc_actuator[v:],
        "cfrc_ext": d.cfrc_ext[b:].ravel(),
        "gait_phase": np.array([np.sin(phase), np.cos(phase)]),
    }


def assert_sliced_by_structure(obs: np.ndarray, structure: dict, fields: dict, label: str) -> None:
    """Each key's slice of the observation, by its own size and in order, is its field, or absent."""
    start = 0
    for key, field in fields.items():
        size = structure[key]
        assert size in (0, field.size), (label, key)
        np.testing.assert_array_equal(obs[start : start + size], field[:size], err_msg=f"{label}: {key}")
        start += size
    assert start == obs.shape[0], label


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_observation_structure(env_id):
    """observation_structure adds up to the observation, whose slices are the MuJoCo fields."""
    env = make(env_id)
    obs, _ = env.reset(seed=0)
    base = env.unwrapped
    structure = base.observation_structure
    facts = FACTS[env_id]
    assert sum(v for k, v in structure.items() if k != "skipped_qpos") == obs.shape[0] == facts.observation_size
    fields = observed_fields(base, facts.first_observed_body, facts.first_observed_dof)
    assert structure["gait_phase"] == 0
    assert all(structure[key] == field.size for key, field in fields.items() if key != "gait_phase")
    assert_sliced_by_structure(obs, structure, fields, env_id)
    env.close()


def test_observation_structure_of_every_keyword():
    """With each include_* and exclude_* keyword flipped, exactly that part appears or goes, and
    observation_structure still slices the observation."""
    flips = {"exclude_current_positions_from_observation": False, "include_gait_phase_in_observation": True}
    flips |= {f"include_{name}_in_observation": False for name in ("cinert", "cvel", "qfrc_actuator", "cfrc_ext")}
    for keyword, value in flips.items():
        env = gym.make("bh-dyn-v0", **{keyword: value})
        obs, _ = env.reset(seed=0)
        base = env.unwrapped
        structure, fields = base.observation_structure, observed_fields(base)
        expected = {key: field.size for key, field in fields.items()} | {"gait_phase": 0}
        if keyword == "include_gait_phase_in_observation":
            expected["gait_phase"] = 2
        elif keyword.startswith("include_"):
            expected[keyword.removeprefix("include_").removesuffix("_in_observation")] = 0
        assert {key: structure[key] for key in fields} == expected, keyword
        assert structure["skipped_qpos"] == (0 if keyword.startswith("exclude_") else 2), keyword
        assert_sliced_by_structure(obs, structure, fields, keyword)


def test_observation_keywords():
    """include_* and exclude_* keywords change the observation as documented."""
    full = gym.make("bh-dyn-v0", exclude_current_positions_from_observation=False)
    assert full.observation_space.shape == (457,)
    lean = gym.make(
        "bh-dyn-v0",
        include_cinert_in_observation=False,
        include_cvel_in_observation=False,
        include_qfrc_actuator_in_observation=False,
        include_cfrc_ext_in_observation=False,
    )
    obs, _ = lean.reset(seed=0)
    assert obs.shape == lean.observation_space.shape == (39,)
    phased = gym.make("bh-dyn-v0", include_gait_phase_in_observation=True)
    obs, _ = phased.reset(seed=0)
    assert obs.shape == (457,)
    reference = phased.unwrapped.reference
    for k in range(1, 30):
        obs, _, _, _, _ = phased.step(np.zeros(14, dtype=np.float32))
        np.testing.assert_allclose(obs[-2:], [np.sin(reference.phase(k)), np.cos(reference.phase(k))])


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize(
    "case", ["one short", "batched", "ragged", "nan", "inf", "strings", "nones", "complex", "none", "masked"]
)
def test_bad_action_raises(env_id, case):
    """Actions of the wrong shape, ragged (NumPy's own error did not name the action), with NaN/inf, not of real
    numbers or with masked entries (NumPy drops the mask) raise a ValueError saying so."""
    n = FACTS[env_id].action_size
    action, message = {
        "one short": (np.zeros(n - 1, dtype=np.float32), "shape"),
        "batched": (np.zeros((2, n), dtype=np.float32), "shape"),
        "ragged": ([[0.0] * n, [0.0]], rf"action must be an array of real numbers of shape \({n},\)"),
        "nan": (np.full(n, np.nan, dtype=np.float32), "finite"),
        "inf": (np.r_[np.zeros(n - 1), np.inf].astype(np.float32), "finite"),
        "strings": (["0.5"] * n, "real numbers"),
        "nones": ([None] * n, "real numbers"),
        "complex": (np.zeros(n, dtype=complex), "real numbers"),
        "none": (None, "real numbers"),
        "masked": (np.ma.array(np.zeros(n), mask=np.arange(n) == 0), "action has masked entries"),
    }[case]
    env = make(env_id)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.unwrapped.step(action)


def assert_as_written(value: float, written: str, label: str) -> None:
    """``value`` rounds to a figure written with ``written``'s digits."""
    digits = len(written.partition(".")[2])
    assert round(float(value), digits) == float(written), f"{label}: {value} is not the card's {written}"


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_home_posture_follows_the_card(env_id):
    """Without reset noise an episode starts in the card's home posture (its mass, CoM height, knee bend and,
    where given, root height), and the reference steps off with the left foot."""
    facts = FACTS[env_id]
    env = make(env_id, reset_noise_scale=0.0)
    env.reset(seed=0)
    base = env.unwrapped
    model, data = base.model, base.data
    root = model.body(base.biped_spec.root_body).id
    assert_as_written(model.body_subtreemass[root], facts.mass_kg, "mass")
    assert_as_written(data.subtree_com[root][2], facts.home_com_height, "CoM height")
    for side in ("right", "left"):
        assert_as_written(abs(data.joint(f"{side}_knee").qpos[0]), facts.home_knee_bend, f"{side} knee")
    if facts.home_root_height is not None:
        assert_as_written(data.qpos[2], facts.home_root_height, "root height")
    feet = base.reference.feet
    moved = np.linalg.norm(feet - feet[0], axis=2) > 1e-3  # per sample and foot
    first = moved.any(axis=1).argmax()
    assert moved[first].tolist() == [False, True]  # the left foot (right, left) steps off
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("bound", ["low", "high"])
def test_out_of_range_action_is_clipped(env_id, bound):
    """Out-of-range actions, beyond either bound, act and are costed as the clipped action."""
    env_a, env_b = make(env_id), make(env_id)
    space = env_a.action_space
    edge = getattr(space, bound)
    beyond = edge + 4 * (edge - (space.low + space.high) / 2)
    env_a.reset(seed=0)
    env_b.reset(seed=0)
    obs_a, _, _, _, info_a = env_a.step(beyond)
    obs_b, _, _, _, info_b = env_b.step(edge)
    np.testing.assert_array_equal(obs_a, obs_b)
    assert info_a["reward_ctrl"] == info_b["reward_ctrl"] == pytest.approx(-0.1 * float(edge @ edge))
    np.testing.assert_array_equal(env_a.unwrapped.data.ctrl, edge)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_finite_beyond_time_limit(env_id):
    """Observations and rewards stay finite for random and extreme actions 500 steps past the limit."""
    steps = FACTS[env_id].episode_steps + 500
    env = make(env_id, max_episode_steps=steps, terminate_when_unhealthy=False)
    high = env.action_space.high
    assert np.array_equal(env.action_space.low, -high)  # symmetric: scaled draws span it
    env.reset(seed=5)
    rng = np.random.default_rng(5)
    for step in range(steps):
        n = len(high)
        action = high * (rng.choice([-1.0, 1.0], n) if step % 2 else rng.uniform(-1, 1, n))
        obs, reward, terminated, truncated, info = env.step(action.astype(np.float32))
        assert np.isfinite(obs).all() and np.isfinite(reward).all(), f"non-finite at step {step}"
        assert all(np.isfinite(info[key]) for key in REWARD_TERMS)
    assert truncated and not terminated
    env.close()


def test_zero_action_rewards_finite_and_bounded():
    """Efficiency is finite at zero action, within [0, K_e) bounded and non-negative as 'paper'."""
    for form in ("bounded", "paper"):
        env = gym.make("bh-dyn-v0", efficiency_form=form)
        env.reset(seed=0)
        for _ in range(40):
            _, reward, terminated, _, info = env.step(np.zeros(14, dtype=np.float32))
            assert np.isfinite(reward) and info["reward_efficiency"] >= 0
            if form == "bounded":
                assert info["reward_efficiency"] < 5.0
            if terminated:
                break


def test_without_reference_has_no_robustness_term():
    """use_reference=False (the paper's Exp. 2 ablation) zeroes the robustness reward only."""
    env = gym.make("bh-dyn-v0", use_reference=False)
    for _, _, _, info in rollout(env, seed=0, steps=50)[1:]:
        assert info["reward_robustness"] == 0.0
        assert info["tracking_error"][2] > 0.0


def test_healthy_reward_only_while_healthy():
    """The survive reward is paid while healthy and the episode ends when the waist drops."""
    env = gym.make("bh-dyn-v0")
    env.reset(seed=0)
    for _ in range(3000):
        _, _, terminated, _, info = env.step(np.zeros(14, dtype=np.float32))
        if terminated:
            break
    assert terminated and info["reward_survive"] == 0.0
    assert not 0.8 < env.unwrapped.data.qpos[2] < 1.5


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_a_healthy_range_that_leaves_out_the_home_or_the_reference_is_warned_about(env_id):
    """A range without the home posture's root height (every episode ends at once), or, with the robustness
    term on, without all of the reference's (a policy tracking it ends), warns at construction; the card's
    default range, and the reference's own range widened by a millimetre, do not."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = make(env_id)
        heights = env.unwrapped.reference.qpos[:, 2]
        home = env.unwrapped.init_qpos[2]
        make(env_id, healthy_z_range=(heights.min() - 1e-3, heights.max() + 1e-3))
        make(env_id, healthy_z_range=(heights.min() + 1e-3, home + 1.0), use_reference=False)
    assert heights.min() < home - 0.05  # the gait lowers the root: the two checks differ
    with pytest.warns(UserWarning, match=r"leaves out the \w+'s height in the home posture"):
        make(env_id, healthy_z_range=(home + 0.5, home + 1.0))
    with pytest.warns(UserWarning, match=r"leaves out \w+ heights of the reference gait .*: tracking it makes"):
        make(env_id, healthy_z_range=(heights.min() + 1e-3, home + 1.0))


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.filterwarnings("ignore:healthy_z_range")  # ranges at the height reached leave out the reference's
def test_a_waist_height_on_a_bound_of_the_healthy_range_is_unhealthy(env_id):
    """The range is open, as Gymnasium's Humanoid's: a seeded step replayed with a bound set to the height it
    reaches ends the episode; the range widened by one float past that height keeps it healthy."""
    action = np.full(make(env_id).action_space.shape, 0.1, dtype=np.float32)

    def first_step(z_range):
        env = make(env_id, healthy_z_range=z_range)
        env.reset(seed=0)
        _, _, terminated, _, info = env.step(action)
        return float(env.unwrapped.data.qpos[2]), terminated, info["reward_survive"], env.unwrapped.is_healthy

    z, *_ = first_step(FACTS[env_id].healthy_z_range)
    below, above = np.nextafter(z, -np.inf), np.nextafter(z, np.inf)
    for z_range in ((z, z + 1.0), (z - 0.5, z)):
        height, terminated, survive, healthy = first_step(z_range)
        assert height == z and terminated and survive == 0.0 and not healthy
    for z_range in ((below, z + 1.0), (z - 0.5, above)):
        height, terminated, survive, healthy = first_step(z_range)
        assert height == z and not terminated and survive > 0.0 and healthy


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_a_state_set_between_steps_is_no_motion(env_id):
    """The step's displacement starts from the CoM before its physics, as in Gymnasium's envs: a robot moved
    1 m by set_state between steps earns what its unmoved twin earns (it read 100 m/s and 1000 forward)."""
    moved, twin = make(env_id), make(env_id)
    action = np.full(moved.action_space.shape, 0.1, dtype=np.float32)
    for env in (moved, twin):
        env.reset(seed=0)
        env.step(action)
    for env, shift in ((moved, 1.0), (twin, 0.0)):  # both set: set_state's mj_forward changes the solver's warm start
        qpos = env.unwrapped.data.qpos.copy()
        qpos[:2] += shift
        env.unwrapped.set_state(qpos, env.unwrapped.data.qvel.copy())
    moved_info, twin_info = moved.step(action)[4], twin.step(action)[4]
    for key in ("x_velocity", "y_velocity", "reward_forward", "reward_efficiency"):
        assert moved_info[key] == pytest.approx(twin_info[key], abs=1e-6), key  # the floor is flat
    np.testing.assert_allclose(moved_info["com"][:2], twin_info["com"][:2] + 1.0, atol=1e-9)


@pytest.mark.parametrize("steps_before", [0, 1, 10])
def test_physics_divergence_ends_the_episode(tmp_path, monkeypatch, steps_before):
    """MuJoCo resets a diverged simulation to qpos0; the env counts that unhealthy, not a fresh start."""
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning to MUJOCO_LOG.TXT in the working folder
    env = gym.make("bh-dyn-v0", max_episode_steps=None)
    env.reset(seed=0)
    hold = np.zeros(14, dtype=np.float32)
    for _ in range(steps_before):
        assert not env.step(hold)[2]
    base = env.unwrapped
    qpos = base.data.qpos.copy()
    qpos[1] += 3.0  # 3 m ahead: MuJoCo's reset to qpos0 jumps 3 m back
    base.set_state(qpos, base.data.qvel.copy())
    base.data.qvel[:] = 1e12  # beyond MuJoCo's mjMAXVAL: it warns and resets the state
    _, _, terminated, _, info = env.step(hold)
    assert base.data.warning[mujoco.mjtWarning.mjWARN_BADQVEL].number > 0
    assert terminated and info["reward_survive"] == 0.0
    assert not base.is_healthy and base.diverged
    # The jump is no motion of the robot's: it read -3000 forward and nearly K_e efficiency.
    assert info["reward_forward"] == info["reward_efficiency"] == info["x_velocity"] == info["y_velocity"] == 0.0
    env.reset(seed=0)
    assert env.unwrapped.is_healthy and not env.step(hold)[2]


@pytest.mark.parametrize("warning", ["BADQPOS", "BADQVEL", "BADQACC"])
def test_each_divergence_warning_makes_the_robot_unhealthy(warning):
    """Any of MuJoCo's three divergence warnings since reset counts as unhealthy, until the next reset."""
    env = gym.make("bh-dyn-v0")
    env.reset(seed=0)
    base = env.unwrapped
    assert base.is_healthy
    base.data.warning[getattr(mujoco.mjtWarning, f"mjWARN_{warning}")].number = 1
    assert not base.is_healthy
    env.reset(seed=0)
    assert base.is_healthy


def test_survive_reward_stops_at_a_fall_without_termination():
    """With terminate_when_unhealthy=False an episode goes on after the fall, and the survive reward is 0."""
    env = gym.make("bh-dyn-v0", terminate_when_unhealthy=False, max_episode_steps=None)
    env.reset(seed=0)
    zero = np.zeros(14, dtype=np.float32)
    for _ in range(200):
        _, _, terminated, _, info = env.step(zero)
        assert not terminated
        if not env.unwrapped.is_healthy:
            break
    assert not env.unwrapped.is_healthy, "the unpowered robot did not fall in 2 s"
    assert info["reward_survive"] == 0.0
    _, _, terminated, _, info = env.step(zero)
    assert not terminated and info["reward_survive"] == 0.0


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_reset_observation_holds_contact_forces(env_id):
    """The first observation's cfrc_ext rows are the reset state's contact forces, as after every step."""
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    base = env.unwrapped
    mujoco.mj_rnePostConstraint(base.model, base.data)
    forces = base.data.cfrc_ext[FACTS[env_id].first_observed_body :].ravel()
    assert np.abs(forces).max() > 100.0  # the robot stands on the floor
    np.testing.assert_array_equal(obs[-forces.size :], forces)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_constructor_argument_errors(env_id):
    """Bad keyword values raise a ValueError naming the argument and the value it was given."""
    cases = [
        ("efficiency_form", "fancy"),
        ("efficiency_epsilon", 0.0),
        ("efficiency_epsilon", "tiny"),
        ("frame_skip", 0),
        ("healthy_z_range", (1.5, 0.8)),
        ("healthy_z_range", (1.0, 1.0)),
        ("healthy_z_range", (1.0,)),
        ("healthy_z_range", None),
        ("healthy_z_range", ("low", "high")),
        ("healthy_z_range", (False, True)),
        ("reset_noise_scale", -1.0),
        ("forward_reward_weight", float("nan")),
        ("gait", 0.4),
        ("xml_file", "no_such_model.xml"),
        ("xml_file", None),
        ("frame_skip", True),
        ("healthy_reward", True),
        ("use_reference", "False"),
        ("terminate_when_unhealthy", "no"),
        ("include_cinert_in_observation", None),
        ("exclude_current_positions_from_observation", 0),
        # Render settings: MuJoCo rendered the free camera for an unknown name, and exited the
        # process at the first frame for a camera id out of range.
        ("camera_name", "bogus"),
        ("camera_id", 99),
        ("camera_id", True),
        ("width", -1),
        ("height", 2.5),
        # Of the wrong kind, they failed deep inside Gymnasium or MuJoCo, some only at the first frame.
        ("width", "64"),
        ("camera_name", 5),
        ("camera_id", -2),
        ("render_mode", "bogus"),
        ("default_camera_config", "x"),
        ("default_camera_config", {"foo": 1.0}),
        ("default_camera_config", {"distance": "far"}),
        ("default_camera_config", {"distance": float("nan")}),
        ("default_camera_config", {"trackbodyid": 1.5}),
        ("default_camera_config", {"lookat": np.zeros(2)}),
    ]
    for name, value in cases:
        with warnings.catch_warnings(), pytest.raises(ValueError, match=name) as raised:
            warnings.simplefilter("ignore")  # gym.make's own warning about an unknown render_mode
            gym.make(env_id, **{name: value})
        assert repr(value) in str(raised.value), (name, value, str(raised.value))
    with pytest.raises(ValueError, match="render_mode must be None or one of"):  # gym.make fails on it first
        load_env_creator(gym.spec(env_id).entry_point)(render_mode=5)


def test_gait_keyword_accepts_fields():
    """gait takes GaitParameters or a dict of its fields; bad fields are named."""
    env = gym.make("bh-dyn-v0", gait={"step_length": 0.3})
    assert env.unwrapped.gait.step_length == 0.3
    np.testing.assert_allclose(env.unwrapped.reference.stride, [0.0, 0.6, 0.0])
    with pytest.raises(ValueError, match="step_lenght"):
        gym.make("bh-dyn-v0", gait={"step_lenght": 0.3})
    with pytest.raises(ValueError, match="single_support"):
        gym.make("bh-dyn-v0", gait={"single_support": -0.8})


def test_xml_file_names_resolve_from_any_working_folder(tmp_path, monkeypatch):
    """A bare name is the package's file even beside one of that name; relative paths are the user's."""
    from bh_dyn_env import robot

    monkeypatch.chdir(tmp_path)
    (tmp_path / "scene.xml").write_text("<mujoco/>")  # a decoy beside the user's code
    mine = tmp_path / "models"
    shutil.copytree(robot.XML_DIR, mine)
    spec = mujoco.MjSpec.from_file(str(mine / "scene.xml"))
    spec.option.timestep = 0.004  # dt 0.02: the user's copy is recognisable
    (mine / "scene.xml").write_text(spec.to_xml())
    assert gym.make("bh-dyn-v0").unwrapped.dt == pytest.approx(0.01)
    for name in ("models/scene.xml", "./models/scene.xml", str(mine / "scene.xml"), Path("models/scene.xml")):
        assert gym.make("bh-dyn-v0", xml_file=name).unwrapped.dt == pytest.approx(0.02), name
    for decoy in ("./scene.xml", Path("scene.xml")):  # asked for by ./, or as a Path
        with pytest.raises(ValueError, match="no body named waist"):
            gym.make("bh-dyn-v0", xml_file=decoy)


def test_invalid_xml_raises(tmp_path):
    """An XML MuJoCo cannot load gives a ValueError naming the file."""
    path = tmp_path / "broken.xml"
    path.write_text("<mujoco><worldbody><body></mujoco>")
    with pytest.raises(ValueError, match="broken.xml"):
        gym.make("bh-dyn-v0", xml_file=str(path))


def test_make_by_module_path_without_import():
    """gym.make('bh_dyn_env:bh-dyn-v0') works in a fresh interpreter without importing the package."""
    code = "import gymnasium as gym; env = gym.make('bh_dyn_env:bh-dyn-v0'); print(env.reset(seed=0)[0].shape)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "(455,)"


@pytest.mark.parametrize("env_id", [env_id for env_id in ENV_IDS if env_id not in MO_IDS])
def test_depth_and_rgbd_render(env_id):
    """depth_array renders a depth image, rgbd_tuple the colour frame and the same depth image; with
    camera_id=-1 the free camera (default_camera_config) renders another view than the track camera."""
    size = {"width": 64, "height": 48}
    depth_env = gym.make(env_id, render_mode="depth_array", **size)
    depth_env.reset(seed=0)
    depth = depth_env.render()
    assert depth.shape == (48, 64) and np.issubdtype(depth.dtype, np.floating) and depth.std() > 0
    rgbd_env = gym.make(env_id, render_mode="rgbd_tuple", **size)
    rgbd_env.reset(seed=0)
    rgb, rgbd_depth = rgbd_env.render()
    assert rgb.shape == (48, 64, 3) and rgb.dtype == np.uint8
    np.testing.assert_allclose(rgbd_depth, depth, atol=1e-6)
    free = gym.make(env_id, render_mode="depth_array", camera_id=-1, **size)
    free.reset(seed=0)
    assert not np.allclose(free.render(), depth)
    for env in (depth_env, rgbd_env, free):
        env.close()


@pytest.mark.parametrize("env_id", [env_id for env_id in ENV_IDS if env_id not in MO_IDS])
def test_render_larger_than_the_driver_allows_names_the_size(env_id):
    """A frame wider than any OpenGL driver's framebuffer raises a ValueError naming width and height at the
    first frame, where the driver's limit is first known (MuJoCo raised a FatalError about its framebuffer)."""
    env = gym.make(env_id, render_mode="rgb_array", width=100_000, height=48)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="width=100000 and height=48 are larger than an offscreen frame"):
        env.render()
    env.close()


def test_camera_settings_mujoco_takes_are_taken():
    """Every camera config MjvCamera takes renders: Gymnasium's default None, MuJoCo's camera-type enum, a bool,
    a list for a vector."""
    configs = (
        None,
        {"type": mujoco.mjtCamera.mjCAMERA_TRACKING, "trackbodyid": 1},
        {"orthographic": True},
        {"lookat": [0.0, 0.0, 1.0], "distance": 3},
    )
    for config in configs:
        env = gym.make("bh-dyn-v0", render_mode="rgb_array", width=32, height=24, camera_id=-1,
                       default_camera_config=config)  # fmt: skip
        env.reset(seed=0)
        assert env.render().shape == (24, 32, 3), config
        env.close()


def test_rgb_render_follows_robot():
    """rgb_array renders frames, by default from the model's track camera, which keeps its offset to the
    robot's CoM; camera_name or camera_id given as None, their defaults in Gymnasium, keep it (the free camera
    rendered)."""
    import mujoco

    env = gym.make("bh-dyn-v0", render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8 and frame.std() > 0
    base = env.unwrapped
    camera = base.model.camera("track").id
    assert base.mujoco_renderer.camera_id == camera
    for unnamed in ({"camera_name": None}, {"camera_id": None}, {"camera_name": None, "camera_id": None}):
        same = gym.make("bh-dyn-v0", render_mode="rgb_array", width=64, height=48, **unnamed)  # Gymnasium's defaults
        same.reset(seed=0)
        np.testing.assert_array_equal(same.render(), frame, err_msg=str(unnamed))
        same.close()
    offset = base.data.cam_xpos[camera] - base.data.subtree_com[1]
    base.data.qpos[1] += 2.0
    mujoco.mj_forward(base.model, base.data)
    np.testing.assert_allclose(base.data.cam_xpos[camera] - base.data.subtree_com[1], offset, atol=1e-9)
    env.close()
