"""Reliability: determinism across processes, vector envs, no leaks, property-based checks."""

from __future__ import annotations

import hashlib
import subprocess
import sys
import tracemalloc

import gymnasium as gym
import mo_gymnasium as mo_gym
import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from bh_dyn_env import robot
from bh_dyn_env.reference import GaitParameters, IKError, generate_reference

ROLLOUT = """
import hashlib, sys
import numpy as np
import gymnasium as gym
import bh_dyn_env
env = gym.make(sys.argv[1])
digest = hashlib.sha256()
obs, _ = env.reset(seed=11)
rng = np.random.default_rng(11)
for _ in range(200):
    obs, reward, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 14).astype(np.float32))
    digest.update(obs.tobytes()); digest.update(np.asarray(reward).tobytes())
    if terminated or truncated:
        obs, _ = env.reset()
print(digest.hexdigest())
"""


def rollout_digest(env_id: str) -> str:
    """The same rollout as ROLLOUT, in this process."""
    env = mo_gym.make(env_id) if env_id.startswith("mo-") else gym.make(env_id)
    digest = hashlib.sha256()
    obs, _ = env.reset(seed=11)
    rng = np.random.default_rng(11)
    for _ in range(200):
        obs, reward, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 14).astype(np.float32))
        digest.update(obs.tobytes())
        digest.update(np.asarray(reward).tobytes())
        if terminated or truncated:
            obs, _ = env.reset()
    return digest.hexdigest()


@pytest.mark.parametrize("env_id", ["bh-dyn-v0", "mo-bh-dyn-v0"])
def test_determinism_across_processes(env_id):
    """Two fresh interpreters and this one produce bit-identical seeded rollouts."""
    runs = {
        subprocess.run(
            [sys.executable, "-c", ROLLOUT, env_id], capture_output=True, text=True, check=True
        ).stdout.strip()
        for _ in range(2)
    }
    assert runs == {rollout_digest(env_id)}


def test_async_vector_env_matches_single_envs():
    """Gymnasium's AsyncVectorEnv steps each copy as a single env with the same seed would."""
    envs = gym.vector.AsyncVectorEnv([lambda: gym.make("bh-dyn-v0") for _ in range(2)])
    singles = [gym.make("bh-dyn-v0") for _ in range(2)]
    obs, _ = envs.reset(seed=[5, 6])
    for env, seed, row in zip(singles, (5, 6), obs, strict=True):
        np.testing.assert_array_equal(env.reset(seed=seed)[0], row)
    actions = np.random.default_rng(0).uniform(-0.2, 0.2, (10, 2, 14)).astype(np.float32)
    for action in actions:
        obs, rewards, *_ = envs.step(action)
        for i, env in enumerate(singles):
            single_obs, single_reward, *_ = env.step(action[i])
            np.testing.assert_array_equal(obs[i], single_obs)
            assert rewards[i] == single_reward
    envs.close()


def test_sb3_subproc_vec_env():
    """SB3's SubprocVecEnv (forkserver workers) makes the env by its module-qualified id."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # Forkserver workers start without the parent's registry: "bh_dyn_env:" imports the package.
    vec = make_vec_env("bh_dyn_env:bh-dyn-v0", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    obs = vec.reset()
    assert obs.shape == (2, 455)
    for _ in range(50):
        obs, rewards, dones, infos = vec.step(np.random.default_rng(1).uniform(-1, 1, (2, 14)).astype(np.float32))
        assert np.isfinite(obs).all() and np.isfinite(rewards).all()
        assert all("reward_forward" in info for info in infos)
    vec.close()


@pytest.mark.parametrize("vector", ["MOSyncVectorEnv", "MOAsyncVectorEnv"])
def test_mo_gymnasium_vector_envs(vector):
    """MO-Gymnasium's vector envs stack vector rewards from every copy."""
    from mo_gymnasium.wrappers import vector as mo_vector

    envs = getattr(mo_vector, vector)([lambda: mo_gym.make("mo-bh-dyn-v0") for _ in range(2)])
    envs.reset(seed=0)
    for _ in range(40):
        _, rewards, *_ = envs.step(np.zeros((2, 14), dtype=np.float32))
        assert rewards.shape == (2, 3) and np.isfinite(rewards).all()
    envs.close()


def test_no_python_memory_growth():
    """After warm-up, thousands of steps and resets leave no Python allocations behind."""
    env = gym.make("bh-dyn-v0")
    rng = np.random.default_rng(0)

    def run(steps: int) -> None:
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 14).astype(np.float32))
            if terminated or truncated:
                env.reset()

    env.reset(seed=0)
    run(3500)  # past the 3000-step table, so the periodic extension has happened
    tracemalloc.start()
    before = tracemalloc.take_snapshot()
    run(3000)
    after = tracemalloc.take_snapshot()
    tracemalloc.stop()
    growth = sum(stat.size_diff for stat in after.compare_to(before, "filename"))
    assert growth < 64 * 1024, f"{growth} bytes kept over 3000 steps"


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    seed=st.integers(0, 2**31 - 1),
    actions=arrays(np.float32, (30, 14), elements=st.floats(-1e6, 1e6, width=32)),
)
def test_any_finite_action_gives_finite_results(seed, actions):
    """For any finite actions, clipped to the actuator range, observations and rewards stay finite."""
    env = gym.make("bh-dyn-v0", terminate_when_unhealthy=False)
    env.reset(seed=seed)
    for action in actions:
        obs, reward, _, _, info = env.step(action)
        assert np.isfinite(obs).all() and np.isfinite(reward)
        assert np.all(np.abs(env.unwrapped.data.ctrl) <= 1.0)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_reset_stays_near_home(seed):
    """Any seed starts within the reset noise of the home keyframe."""
    env = gym.make("bh-dyn-v0")
    env.reset(seed=seed)
    base = env.unwrapped
    qpos, qvel = base.data.qpos, base.data.qvel
    home = base.init_qpos
    assert np.abs(qpos[:3] - home[:3]).max() <= 0.01 and np.abs(qpos[7:] - home[7:]).max() <= 0.01
    assert np.linalg.norm(qpos[3:7]) == pytest.approx(1.0)
    assert np.abs(qvel).max() <= 0.01


def test_reset_noise_is_uniform_on_both_sides():
    """The reset noise is uniform in [-0.01, 0.01] on every qpos (but the renormalised quaternion) and qvel
    entry: over a few seeds each reaches near both ends and averages near 0."""
    env = gym.make("bh-dyn-v0")
    base = env.unwrapped
    positions, velocities = [], []
    for seed in range(8):
        env.reset(seed=seed)
        position = base.data.qpos - base.init_qpos
        positions.append(np.concatenate([position[:3], position[7:]]))
        velocities.append(base.data.qvel - base.init_qvel)
    for name, offsets in (("qpos", np.ravel(positions)), ("qvel", np.ravel(velocities))):
        assert offsets.min() < -0.009 and offsets.max() > 0.009, name
        assert abs(offsets.mean()) < 0.002, name  # about 140 draws of std 0.0058


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(str(robot.SCENE_XML))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    step_length=st.floats(0.0, 0.7),
    step_width=st.floats(0.3, 0.6),
    single=st.integers(30, 120),
    double=st.integers(5, 40),
    com_height=st.floats(0.70, 0.86),
    swing_height=st.floats(0.0, 0.15),
)
# Most random draws are out of reach; these reachable gaits make sure the checks below run.
@example(step_length=0.4, step_width=0.455, single=80, double=20, com_height=0.81, swing_height=0.1)  # the paper's
@example(step_length=0.2, step_width=0.4, single=60, double=10, com_height=0.78, swing_height=0.05)
@example(step_length=0.0, step_width=0.455, single=80, double=20, com_height=0.81, swing_height=0.1)  # in place
def test_any_gait_is_valid_or_refused(model, step_length, step_width, single, double, com_height, swing_height):
    """Every gait either generates a reference within limits that the model reaches, or is refused."""
    gait = GaitParameters(
        step_length=step_length,
        step_width=step_width,
        single_support=single / 100,
        double_support=double / 100,
        com_height=com_height,
        swing_height=swing_height,
    )
    try:
        reference = generate_reference(model, robot.BIPED_SPEC, gait, 0.01, use_cache=False)
    except IKError as error:
        assert "reduce step_length or step_width, or change swing_height or com_height" in str(error)
        return  # refused with a clear error: acceptable, never a silently wrong reference
    data = mujoco.MjData(model)
    for k in range(0, len(reference), 25):
        data.qpos[:] = reference.qpos[k]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        np.testing.assert_allclose(data.subtree_com[1], reference.com[k], atol=1e-5)
        feet = [data.site(name).xpos for name in robot.BIPED_SPEC.feet]
        np.testing.assert_allclose(feet, reference.feet[k], atol=1e-5)
    for name in robot.ACTUATED_JOINTS:
        joint = model.joint(name)
        q = reference.qpos[:, joint.qposadr[0]]
        assert joint.range[0] <= q.min() and q.max() <= joint.range[1]
    assert np.abs(np.diff(reference.extended(2000).com, axis=0)).max() < 0.03  # no jumps, even across wraps
