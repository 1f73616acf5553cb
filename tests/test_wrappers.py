"""The wrappers: ActionNoise on any Box-action env, LIPMTrackingReward on MuJoCo bipeds."""

from __future__ import annotations

import copy
import dataclasses
import pickle

import gymnasium as gym
import mo_gymnasium as mo_gym
import mujoco
import numpy as np
import pytest
from gymnasium.spaces import Box, Discrete

from bh_dyn_env import robot
from bh_dyn_env.envs import humanoid_model
from bh_dyn_env.reference import BipedSpec, GaitParameters
from bh_dyn_env.wrappers import ActionNoise, LIPMTrackingReward

DRAWS = 10_000


class RecordingEnv(gym.Env):
    """An env that only records the action it receives, so noise statistics cost no physics."""

    observation_space = Box(-1.0, 1.0, (1,))

    def __init__(self, low=(-1.0, 0.0, -0.4, -2.0), high=(1.0, 2.0, 0.4, 6.0)):
        self.action_space = Box(np.array(low, dtype=np.float32), np.array(high, dtype=np.float32))
        self.received: list[np.ndarray] = []

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(1, dtype=np.float32), {"start": float(self.np_random.random())}

    def step(self, action):
        self.received.append(np.array(action))
        return np.zeros(1, dtype=np.float32), 0.0, False, False, {}


def noise_draws(env: ActionNoise, action: np.ndarray, n: int) -> np.ndarray:
    """The noise the wrapped RecordingEnv received over ``n`` steps with the same action."""
    recorder = env.unwrapped
    recorder.received.clear()
    for _ in range(n):
        env.step(action)
    return np.array(recorder.received) - action


def make(env_id: str) -> gym.Env:
    return mo_gym.make(env_id) if env_id.startswith("mo-") else gym.make(env_id)


# --------------------------------------------------------------------------- ActionNoise
@pytest.mark.parametrize("sigma", [0.1, 0.3])
def test_noise_std_is_sigma_times_half_range(sigma):
    """Over 10k draws the std of each dimension is sigma x half-range within 5%, the mean near zero."""
    env = ActionNoise(RecordingEnv(), sigma=sigma)
    env.reset(seed=0)
    middle = (env.action_space.low + env.action_space.high) / 2
    noise = noise_draws(env, middle, DRAWS)
    expected = sigma * (env.action_space.high - env.action_space.low) / 2
    np.testing.assert_allclose(noise.std(axis=0), expected, rtol=0.05)
    assert np.all(np.abs(noise.mean(axis=0)) < 4 * expected / np.sqrt(DRAWS))


def test_noise_is_gaussian_and_independent_across_dimensions():
    """Standardised draws have Gaussian tail fractions and uncorrelated dimensions."""
    env = ActionNoise(RecordingEnv(), sigma=0.05)
    env.reset(seed=1)
    middle = (env.action_space.low + env.action_space.high) / 2
    z = noise_draws(env, middle, DRAWS) / (0.05 * (env.action_space.high - env.action_space.low) / 2)
    within_one = np.mean(np.abs(z) < 1.0, axis=0)
    np.testing.assert_allclose(within_one, 0.6827, atol=0.015)
    correlation = np.corrcoef(z.T) - np.eye(z.shape[1])
    assert np.abs(correlation).max() < 0.04


@pytest.mark.parametrize("bound", ["low", "high"])
def test_noisy_action_is_kept_inside_the_space(bound):
    """At either bound half the draws are clipped onto it; nothing ever leaves the space."""
    env = ActionNoise(RecordingEnv(), sigma=0.5)
    env.reset(seed=2)
    low, high = env.action_space.low, env.action_space.high
    edge = getattr(env.action_space, bound)
    received = noise_draws(env, edge, 2000) + edge
    assert np.all(received <= high) and np.all(received >= low)
    np.testing.assert_allclose(np.mean(received == edge, axis=0), 0.5, atol=0.05)
    assert all(action.dtype == np.float32 for action in env.unwrapped.received)


def test_same_seed_same_noise_other_seed_other_noise():
    """reset(seed=s) reproduces the noise; another seed changes it; a reset without seed continues."""
    action = np.zeros(4, dtype=np.float32)

    def draws(seed: int | None, reseed_after: int | None = None) -> np.ndarray:
        env = ActionNoise(RecordingEnv(), sigma=0.1)
        env.reset(seed=seed)
        first = noise_draws(env, action, 50)
        env.reset(seed=reseed_after)
        return np.concatenate([first, noise_draws(env, action, 50)])

    np.testing.assert_array_equal(draws(3), draws(3))
    assert not np.allclose(draws(3)[:50], draws(4)[:50])
    continued = draws(3)
    assert not np.allclose(continued[:50], continued[50:])  # the stream goes on across resets
    np.testing.assert_array_equal(draws(3, reseed_after=3)[50:], draws(3)[:50])


def test_env_randomness_is_untouched():
    """The wrapped env draws the same random numbers as without the wrapper, after noisy steps too."""
    plain, wrapped = RecordingEnv(), ActionNoise(RecordingEnv(), sigma=0.2)
    assert plain.reset(seed=5)[1] == wrapped.reset(seed=5)[1]
    for env in (plain, wrapped):
        noise_draws(env, np.zeros(4, dtype=np.float32), 20)
    assert plain.reset()[1] == wrapped.reset()[1]  # the env's stream, continued: the noise drew none of it
    env_a, env_b = gym.make("bh-dyn-v0"), ActionNoise(gym.make("bh-dyn-v0"))
    np.testing.assert_array_equal(env_a.reset(seed=6)[0], env_b.reset(seed=6)[0])


def test_step_results_pass_through():
    """Only the action changes: a vector reward, both flags and info come back as the env returned them."""

    class EndingEnv(RecordingEnv):
        def step(self, action):
            super().step(action)
            return np.ones(1, dtype=np.float32), np.array([1.5, -2.0]), True, True, {"applied": np.array(action)}

    env = ActionNoise(EndingEnv(), sigma=0.3)
    env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(np.zeros(4, dtype=np.float32))
    np.testing.assert_array_equal(reward, [1.5, -2.0])
    assert terminated is True and truncated is True
    np.testing.assert_array_equal(info["applied"], env.unwrapped.received[-1])
    assert np.any(info["applied"] != 0)  # the env was given the noisy action


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_zero_sigma_passes_actions_through(dtype):
    """sigma=0 applies the action as given (clipped), in its own precision: a float64 action was rounded to the
    space's float32, 0.1 reaching the env as 0.10000000149."""
    env = ActionNoise(RecordingEnv(), sigma=0.0)
    env.reset(seed=0)
    action = np.array([0.1, 1.5, 0.9, -1.0], dtype=dtype)
    env.step(action)
    received = env.unwrapped.received[-1]
    assert received.dtype == dtype
    high = env.action_space.high[2]  # the clipped entry lands on the space's float32 bound
    np.testing.assert_array_equal(received, np.array([0.1, 1.5, high, -1.0], dtype=dtype))
    for narrower in (np.array([0, 1, 1, -1]), np.zeros(4, dtype=np.float16)):  # no floats wider: the space's dtype
        env.step(narrower)
        assert env.unwrapped.received[-1].dtype == np.float32
        assert env.action_space.contains(env.unwrapped.received[-1])
    env.step([0.1, 1.5, 0.9, -1.0])  # Python floats are doubles
    assert env.unwrapped.received[-1].dtype == np.float64 and env.unwrapped.received[-1][0] == 0.1


def test_per_dimension_sigma():
    """An array sigma sets each dimension's fraction; zero entries stay noiseless."""
    env = ActionNoise(RecordingEnv(), sigma=[0.0, 0.2, 0.0, 0.1])
    env.reset(seed=0)
    middle = (env.action_space.low + env.action_space.high) / 2
    noise = noise_draws(env, middle, DRAWS)
    np.testing.assert_allclose(noise.std(axis=0), [0.0, 0.2, 0.0, 0.4], rtol=0.05)


@pytest.mark.filterwarnings("ignore:.*is out of date:DeprecationWarning")
@pytest.mark.parametrize(
    "env_id", ["Humanoid-v4", "Humanoid-v5", "mo-humanoid-v4", "mo-humanoid-v5", "bh-dyn-v0", "mo-humanoid-lipm-v0"]
)
def test_noise_reaches_the_simulator(env_id):
    """On Gymnasium, MO-Gymnasium and our envs the simulator's ctrl is the noisy action, reproducibly."""

    def controls(seed: int) -> tuple[np.ndarray, gym.Env]:
        env = ActionNoise(make(env_id), sigma=0.1)
        env.reset(seed=seed)
        zero = np.zeros(env.action_space.shape, dtype=np.float32)
        applied = []
        for _ in range(5):
            _, reward, _, _, _ = env.step(zero)
            applied.append(env.unwrapped.data.ctrl.copy())
        reward_space = getattr(env.unwrapped, "reward_space", None)
        assert np.shape(reward) == (reward_space.shape if reward_space is not None else ())
        return np.array(applied), env

    applied, env = controls(seed=0)
    half_range = (env.action_space.high - env.action_space.low) / 2
    assert np.all(np.abs(applied) <= env.action_space.high)
    assert 0.03 < np.std(applied / half_range) < 0.3  # noise of about sigma = 0.1
    np.testing.assert_array_equal(applied, controls(seed=0)[0])
    assert not np.allclose(applied, controls(seed=1)[0])


def test_stacked_noise_wrappers_draw_independently():
    """Two ActionNoise wrappers on each other add independent noise: std sqrt(2) sigma, not 2 sigma."""
    env = ActionNoise(ActionNoise(RecordingEnv(low=(-10.0,) * 4, high=(10.0,) * 4), sigma=0.01), sigma=0.01)
    env.reset(seed=0)
    std = noise_draws(env, np.zeros(4, dtype=np.float32), 4000).std() / 10.0  # in half-ranges
    assert std == pytest.approx(0.01 * np.sqrt(2), rel=0.05)


def test_make_recreates_the_wrapper():
    """RecordConstructorArgs: the wrapped env's spec recreates the wrapper with its sigma."""
    env = ActionNoise(gym.make("bh-dyn-v0"), sigma=0.2)
    remade = gym.make(env.spec)
    assert isinstance(remade, ActionNoise) and remade.sigma.tolist() == [0.2] * 14


@pytest.mark.parametrize("sigma", [-0.1, float("nan"), float("inf"), "loud", [0.1, 0.2], "0.1", True])
def test_bad_sigma_is_named(sigma):
    """A negative, non-finite, non-numeric (a numeric string or a bool too) or wrongly shaped sigma is named."""
    with pytest.raises(ValueError, match="sigma"):
        ActionNoise(RecordingEnv(), sigma=sigma)


@pytest.mark.parametrize("space", [Discrete(3), Box(-np.inf, np.inf, (2,))])
def test_unbounded_or_discrete_actions_are_refused(space):
    """An env without a bounded Box action space raises a ValueError naming env."""
    env = RecordingEnv()
    env.action_space = space
    with pytest.raises(ValueError, match="env must have a bounded Box action space"):
        ActionNoise(env)


def test_wrong_action_is_named():
    """An action of the wrong shape, not of numbers, with masked entries or ragged raises a ValueError saying which."""
    env = ActionNoise(RecordingEnv())
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3, dtype=np.float32))
    with pytest.raises(ValueError, match="real numbers"):
        env.step(["0.5"] * env.action_space.shape[0])
    with pytest.raises(ValueError, match="action has masked entries"):
        env.step(np.ma.masked_invalid([0.5, np.nan, 0.5, 0.5]))
    with pytest.raises(ValueError, match="action must be an array of real numbers of shape"):
        env.step([[0.5, 0.5], [0.5]])


def test_matrix_actions_pass_the_finiteness_check():
    """A 2-D Box action is checked as a whole: its own dot product failed on any shape but a vector."""
    env = ActionNoise(RecordingEnv(low=np.full((2, 3), -1.0), high=np.full((2, 3), 1.0)), sigma=0.0)
    env.reset(seed=0)
    env.step(np.full((2, 3), 0.5, dtype=np.float32))
    np.testing.assert_array_equal(env.unwrapped.received[-1], np.full((2, 3), 0.5))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full((2, 3), np.nan, dtype=np.float32))


@pytest.mark.parametrize("env_id", ["bh-dyn-v0", "Humanoid-v5"])
@pytest.mark.parametrize("bad", [np.inf, np.nan])
def test_non_finite_action_is_refused_not_clipped(env_id, bad):
    """A NaN or infinite action is refused as the package's envs refuse it, not clipped or passed to MuJoCo."""
    env = ActionNoise(gym.make(env_id), sigma=0.0)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    action[0] = bad
    with pytest.raises(ValueError, match="finite"):
        env.step(action)


# --------------------------------------------------------------------------- LIPMTrackingReward
def tracked_rollout(env: gym.Env, steps: int, seed: int = 0) -> list[tuple[float, dict]]:
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    out = []
    for _ in range(steps):
        _, reward, _, _, info = env.step(rng.uniform(-0.4, 0.4, env.action_space.shape).astype(np.float32))
        out.append((reward, info))
    return out


@pytest.mark.parametrize(
    "env_id, spec, kwargs",
    [
        ("humanoid-lipm-v0", humanoid_model.BIPED_SPEC, {}),  # its gait, not the paper's, which its dt refuses
        ("bh-dyn-v0", robot.BIPED_SPEC, {}),  # tracks its 14 joints, passive knees too, not the IK's 12
        ("bh-dyn-v0", robot.BIPED_SPEC, {"gait": {"step_length": 0.3}}),  # the paper's gait was tracked
    ],
)
def test_tracking_term_equals_the_envs_own(env_id, spec, kwargs):
    """On a package env without its reference, the wrapper's defaults restore exactly its robustness term."""
    own = tracked_rollout(gym.make(env_id, **kwargs), 40)
    base = gym.make(env_id, use_reference=False, **kwargs)
    wrapped = tracked_rollout(LIPMTrackingReward(base, spec), 40)
    for (own_reward, own_info), (reward, info) in zip(own, wrapped, strict=True):
        assert info["reward_robustness"] == pytest.approx(own_info["reward_robustness"], rel=1e-12, abs=1e-15)
        assert reward == pytest.approx(own_reward, rel=1e-12)
        np.testing.assert_array_equal(info["tracking_error"], own_info["tracking_error"])
        np.testing.assert_array_equal(info["reference_joints"], own_info["reference_joints"])


@pytest.fixture(scope="module")
def humanoid_v5():
    """Gymnasium's Humanoid-v5 with the tracking term, from the standing home."""
    base = gym.make("Humanoid-v5", terminate_when_unhealthy=False)
    home = humanoid_model.home_posture(base.unwrapped.model)
    return LIPMTrackingReward(base, humanoid_model.GYMNASIUM_SPEC, humanoid_model.GAIT, home=home)


def test_tracking_on_gymnasium_humanoid(humanoid_v5):
    """On Humanoid-v5 the reward gains R_r, computed from the simulation against the reference."""
    env = humanoid_v5
    _, info = env.reset(seed=0)
    reference = env.reference
    np.testing.assert_array_equal(info["reference_com"], reference.com[0])
    model, data = env.unwrapped.model, env.unwrapped.data
    feet = [model.geom(name).id for name in humanoid_model.FOOT_SPHERES]
    legs = [model.joint(name).qposadr[0] for name in humanoid_model.LEG_JOINTS]
    rng = np.random.default_rng(0)
    steps = len(reference) + 30  # past the generated samples: the reference extends
    for _ in range(steps):
        _, reward, _, _, info = env.step(rng.uniform(-0.4, 0.4, 17).astype(np.float32))
        errors = [
            np.sum((data.subtree_com[1] - info["reference_com"]) ** 2),
            np.sum((data.geom_xpos[feet] - info["reference_feet"]) ** 2),
            np.sum((data.qpos[legs] - info["reference_joints"]) ** 2),
        ]
        np.testing.assert_allclose(info["tracking_error"], errors, rtol=1e-12)
        expected = -0.5 * 20.0 * (0.02 * errors[0] + 0.02 * errors[1] + 0.1 * errors[2])
        assert info["reward_robustness"] == pytest.approx(expected, rel=1e-12)
        others = info["reward_forward"] + info["reward_survive"] + info["reward_ctrl"] + info["reward_contact"]
        assert reward == pytest.approx(others + expected, rel=1e-9, abs=1e-9)
    np.testing.assert_allclose(info["reference_com"], reference.extended(steps + 1).com[steps], atol=1e-9)


def test_gymnasium_humanoid_reference_is_reachable(humanoid_v5):
    """Replayed on Humanoid-v5's model, the foot spheres' centres and the CoM are on their targets, joints in range."""
    env = humanoid_v5
    model, reference = env.unwrapped.model, env.reference
    d = mujoco.MjData(model)
    feet = [model.geom(name).id for name in humanoid_model.FOOT_SPHERES]
    for k in range(len(reference)):
        d.qpos[:] = reference.qpos[k]
        mujoco.mj_kinematics(model, d)
        mujoco.mj_comPos(model, d)
        assert np.abs(d.geom_xpos[feet] - reference.feet[k]).max() < 1e-5
        assert np.abs(d.subtree_com[1] - reference.com[k]).max() < 1e-5
    for name in humanoid_model.LEG_JOINTS:
        joint = model.joint(name)
        q = reference.qpos[:, joint.qposadr[0]]
        assert joint.range[0] <= q.min() and q.max() <= joint.range[1], name


@pytest.mark.parametrize("clone", [copy.deepcopy, lambda env: pickle.loads(pickle.dumps(env))])
def test_copied_tracking_wrapper_measures_its_own_simulation(humanoid_v5, clone):
    """A pickled or deep-copied wrapper tracks its new env's state: its views were frozen copies before."""
    copied = clone(humanoid_v5)
    assert copied.unwrapped.data is not humanoid_v5.unwrapped.data
    np.testing.assert_array_equal(
        [info["tracking_error"] for _, info in tracked_rollout(copied, 5)],
        [info["tracking_error"] for _, info in tracked_rollout(humanoid_v5, 5)],
    )
    np.testing.assert_array_equal(copied._tracker.measure()[:3], copied.unwrapped.data.subtree_com[1])


def test_tracking_wrapper_spec_round_trips_through_json(humanoid_v5):
    """The recorded spec and home come back from JSON as a dict and a list, and remake the same wrapper."""
    remade = gym.make(gym.envs.registration.EnvSpec.from_json(humanoid_v5.spec.to_json()))
    assert isinstance(remade, LIPMTrackingReward)
    for (reward, info), (own_reward, own_info) in zip(
        tracked_rollout(remade, 5), tracked_rollout(humanoid_v5, 5), strict=True
    ):
        assert reward == own_reward
        np.testing.assert_array_equal(info["tracking_error"], own_info["tracking_error"])


def test_tracking_wrapper_arguments_are_validated():
    """Bad envs, weights, names and home postures raise ValueErrors that name them."""
    spec, gait = humanoid_model.GYMNASIUM_SPEC, humanoid_model.GAIT
    with pytest.raises(ValueError, match="single-objective"):
        LIPMTrackingReward(mo_gym.make("mo-humanoid-v5"), spec, gait)
    with pytest.raises(ValueError, match="MuJoCo"):
        LIPMTrackingReward(gym.make("CartPole-v1"), spec, gait)
    with pytest.raises(ValueError, match="feet_tracking_weight"):
        LIPMTrackingReward(gym.make("Humanoid-v5"), spec, gait, feet_tracking_weight=float("nan"))
    with pytest.raises(ValueError, match="com_tracking_weight"):
        LIPMTrackingReward(gym.make("Humanoid-v5"), spec, gait, com_tracking_weight="0.1")
    with pytest.raises(ValueError, match="left_toe"):
        bad = BipedSpec(spec.root_body, ("right_foot", "left_toe"), spec.leg_joints, spec.forward, None)
        LIPMTrackingReward(gym.make("Humanoid-v5"), bad, gait)
    with pytest.raises(ValueError, match="home"):
        LIPMTrackingReward(gym.make("Humanoid-v5"), spec, gait, home=np.zeros(5))
    with pytest.raises(ValueError, match="spec"):
        LIPMTrackingReward(gym.make("Humanoid-v5"), None, gait)
    with pytest.raises(ValueError, match="spec lacks feet, leg_joints, which a BipedSpec requires"):
        LIPMTrackingReward(gym.make("Humanoid-v5"), {"root_body": "torso"}, gait)  # a TypeError before
    with pytest.raises(ValueError, match="spec has no field 0, toes"):  # a TypeError from sorting the keys before
        LIPMTrackingReward(gym.make("Humanoid-v5"), {"root_body": "torso", 0: 1, "toes": 2}, gait)
    with pytest.raises(ValueError, match="gait"):
        LIPMTrackingReward(gym.make("Humanoid-v5"), spec, 0.4)
    with pytest.raises(ValueError, match="step_lenght"):
        LIPMTrackingReward(gym.make("Humanoid-v5"), spec, {"step_lenght": 0.3})
    with pytest.raises(ValueError, match="use_reference=False"):  # it would pay the term twice
        LIPMTrackingReward(gym.make("humanoid-lipm-v0"), humanoid_model.BIPED_SPEC, gait)
    once = LIPMTrackingReward(gym.make("humanoid-lipm-v0", use_reference=False), humanoid_model.BIPED_SPEC, gait)
    with pytest.raises(ValueError, match="already wrapped in LIPMTrackingReward"):  # the same, one info entry shown
        LIPMTrackingReward(gym.wrappers.ClipAction(once), humanoid_model.BIPED_SPEC, gait)
    for joints in ("right_knee", [], [3], 3):  # 3: a TypeError from recording it before
        with pytest.raises(ValueError, match="joints must be a non-empty sequence of joint names"):
            LIPMTrackingReward(gym.make("Humanoid-v5"), spec, gait, joints=joints)
    with pytest.raises(ValueError, match="no_such_joint"):
        LIPMTrackingReward(gym.make("Humanoid-v5"), spec, gait, joints=["no_such_joint"])
    # Both were tracked without a word: the free joint's x as an angle, a knee twice.
    with pytest.raises(ValueError, match="joints: 'root' is a free joint; only hinge and slide joints"):
        LIPMTrackingReward(gym.make("Humanoid-v5"), spec, gait, joints=["right_knee", "root"])
    with pytest.raises(ValueError, match=r"joints must be distinct, got \['right_knee', 'right_knee'\]"):
        LIPMTrackingReward(gym.make("Humanoid-v5"), spec, gait, joints=["right_knee", "right_knee"])


def test_tracking_wrapper_records_its_joints():
    """joints= goes into the env spec, so a remade env tracks the same joints."""
    names = ["right_knee", "left_knee"]
    base = gym.make("bh-dyn-v0", use_reference=False)
    env = LIPMTrackingReward(base, robot.BIPED_SPEC, joints=names)
    assert env.spec.additional_wrappers[-1].kwargs["joints"] == names
    _, info = env.reset(seed=0)
    assert info["reference_joints"].shape == (2,)


def test_tracking_wrapper_takes_a_gait_dict():
    """A dict of gait fields changes the paper's defaults, as the environments' gait keyword does."""
    home = humanoid_model.home_posture(gym.make("Humanoid-v5").unwrapped.model)
    paper = GaitParameters()
    fields = {
        name: value for name, value in dataclasses.asdict(humanoid_model.GAIT).items() if value != getattr(paper, name)
    }
    wrapped = LIPMTrackingReward(gym.make("Humanoid-v5"), humanoid_model.GYMNASIUM_SPEC, fields, home=home)
    assert wrapped.reference.dt == pytest.approx(0.015)
    assert wrapped.reference.stride[0] == pytest.approx(2 * humanoid_model.GAIT.step_length)
