"""Properties of the LIPM reference gait and its IK joint targets."""

from __future__ import annotations

import dataclasses
import json
import re
import struct
import zipfile
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from bh_dyn_env import robot
from bh_dyn_env.envs import humanoid_model
from bh_dyn_env.reference import GaitParameters, IKError, generate_reference, home_qpos, plan_gait, replay_errors
from bh_dyn_env.reference.tracking import ReferenceTracker
from bh_dyn_env.reference.trajectory import CACHE_DIR, ReferenceTrajectory, _key

DT = 0.01


@pytest.fixture(scope="module")
def reference(bh_model):
    return generate_reference(bh_model, robot.BIPED_SPEC, GaitParameters(), DT, use_cache=False)


@pytest.fixture(scope="module")
def plan(bh_model, reference):
    from bh_dyn_env.reference.ik import WholeBodyIK

    com, feet, _ = WholeBodyIK(bh_model, robot.BIPED_SPEC).frame_poses(home_qpos(bh_model, robot.BIPED_SPEC))
    return plan_gait(GaitParameters(), DT, com, feet, np.array(robot.FORWARD))


def single_support(stance: np.ndarray) -> np.ndarray:
    return stance.sum(axis=1) == 1


def test_lipm_equation_holds_in_single_support(plan):
    """In single support the sampled CoM obeys x'' = (g / z_c) (x - p) about the stance sole."""
    com, stance = plan.com, plan.stance
    interior = single_support(stance)
    interior[1:-1] &= interior[:-2] & interior[2:]
    interior[[0, -1]] = False
    k = np.flatnonzero(interior)
    acc = (com[k + 1] - 2 * com[k] + com[k - 1]) / DT**2  # from the samples, not the formula
    pivot = plan.feet[k, np.argmax(stance[k], axis=1)]
    lipm = plan.omega**2 * (com[k] - pivot)
    np.testing.assert_allclose(acc[:, :2], lipm[:, :2], atol=2e-3)
    np.testing.assert_allclose(com[k, 2], com[k[0], 2])  # on the CoM plane
    assert plan.omega == pytest.approx(np.sqrt(9.81 / GaitParameters().com_height))


def test_com_continuous_at_support_switches(plan):
    """Position and velocity are continuous where single and double support meet."""
    ds = ~single_support(plan.stance)
    switches = np.flatnonzero(ds[1:] != ds[:-1]) + 1
    assert len(switches) >= 6
    for k in switches:
        # Extrapolate the phase before the switch to the first sample after it.
        predicted = plan.com[k - 1] + plan.com_vel[k - 1] * DT + 0.5 * plan.com_acc[k - 1] * DT**2
        assert np.abs(predicted - plan.com[k]).max() < 0.1 * DT**2 * 30, k  # jerk-sized, not a jump
        assert np.abs(plan.com_vel[k] - plan.com_vel[k - 1]).max() < 3.0 * DT, k  # bounded acceleration
    # A jump would not shrink with the sampling period; continuity does.
    fine = plan_gait(GaitParameters(), 0.001, plan.com[0], plan.feet[0], np.array(robot.FORWARD))
    assert np.abs(np.diff(fine.com_vel, axis=0)).max() < 0.1 * np.abs(np.diff(plan.com_vel, axis=0)).max() * 1.5


def test_ik_replay_matches_targets(bh_model, reference):
    """Replayed kinematically, the soles and the CoM lie within 1e-5 m of their targets."""
    worst_feet, worst_com = replay_errors(bh_model, robot.BIPED_SPEC, reference)
    assert worst_feet < 1e-5 and worst_com < 1e-5


def test_ik_reaches_far_targets_within_the_limits(bh_model):
    """From home, the IK reaches the CoM and feet of random postures inside the joint limits
    (full steps threw legs onto their limits and stalled there on 4 of these 40)."""
    from bh_dyn_env.reference.ik import WholeBodyIK

    ik, home = WholeBodyIK(bh_model, robot.BIPED_SPEC), home_qpos(bh_model, robot.BIPED_SPEC)
    rng = np.random.default_rng(0)
    residuals = []
    for _ in range(40):
        posture = home.copy()
        posture[ik.joint_qpos] = rng.uniform(ik.lower, ik.upper)
        com, feet, quats = ik.frame_poses(posture)
        residuals.append(ik.solve(home, com, feet, quats)[1])
    assert sum(r > 1e-6 for r in residuals) <= 1, sorted(residuals)[-5:]


def test_replay_errors_measure_a_displaced_target(bh_model, reference):
    """replay_errors reports a target moved off the reached pose by the distance it was moved."""
    feet, com = reference.feet.copy(), reference.com.copy()
    feet[7, 1] += np.array([0.003, 0.0, 0.004])  # 5 mm off, left foot of sample 7
    com[11] += np.array([0.0, 0.02, 0.0])
    moved = dataclasses.replace(reference, feet=feet, com=com)
    worst_feet, worst_com = replay_errors(bh_model, robot.BIPED_SPEC, moved)
    assert worst_feet == pytest.approx(0.005, abs=1e-5) and worst_com == pytest.approx(0.02, abs=1e-5)


def test_joint_targets_within_limits(bh_model, reference):
    """Every joint target lies inside the model's joint range."""
    for name in robot.ACTUATED_JOINTS:
        joint = bh_model.joint(name)
        q = reference.qpos[:, joint.qposadr[0]]
        low, high = joint.range
        assert q.min() >= low and q.max() <= high, name


def test_starts_from_home(bh_model, reference):
    """The first sample is the home keyframe."""
    np.testing.assert_allclose(reference.qpos[0], home_qpos(bh_model, robot.BIPED_SPEC), atol=1e-6)
    assert reference.stance[0].all()


def test_footholds_follow_gait_parameters(plan):
    """After the first step the footholds advance by step_length and alternate by step_width."""
    gait = GaitParameters()
    holds = plan.footholds[2:]
    np.testing.assert_allclose(np.diff(holds[:, 1]), gait.step_length, atol=1e-9)
    np.testing.assert_allclose(np.abs(np.diff(holds[:, 0])), gait.step_width, atol=1e-9)


@pytest.mark.parametrize("width", [0.40, 0.50])
def test_a_step_width_other_than_the_home_spacing_moves_the_walks_midline(bh_model, width):
    """The first step pivots on the right foot where it stands at home, so the walk's midline lies step_width / 2
    from that foot. It stayed between the home feet, which put the first step off the primitive: at 0.4 m the
    launch threw the CoM 0.15 m past the midline, its ZMP 0.9 m from it, and the IK failed."""
    from bh_dyn_env.reference.ik import WholeBodyIK

    com, feet, _ = WholeBodyIK(bh_model, robot.BIPED_SPEC).frame_poses(home_qpos(bh_model, robot.BIPED_SPEC))
    gait = GaitParameters(step_width=width)
    plan = plan_gait(gait, DT, com, feet, np.array(robot.FORWARD))
    left = np.cross([0.0, 0.0, 1.0], robot.FORWARD)
    lateral = plan.footholds @ left
    right_home = feet[0] @ left
    np.testing.assert_allclose(lateral[0], right_home)
    np.testing.assert_allclose(lateral[2:], right_home + width * (np.arange(len(lateral) - 2) % 2 == 0), atol=1e-9)
    launch = ~single_support(plan.stance)
    launch[np.argmax(single_support(plan.stance)) :] = False
    zmp = (plan.com - plan.com_acc * (plan.com[:, 2:] - feet[0, 2]) / 9.81)[launch] @ left
    assert (feet[:, :2] @ left[:2]).min() < zmp.min() and zmp.max() < (feet[:, :2] @ left[:2]).max()
    generate_reference(bh_model, robot.BIPED_SPEC, gait, DT, use_cache=False)  # within the legs' reach


def test_footholds_keep_the_com_on_the_walking_primitive(plan):
    """From the second step on, each single support is the primitive's symmetric swing: the CoM leaves
    as far ahead of the stance sole as it came in behind it, at the same forward and the opposite
    lateral speed. A foothold off the primitive would break the symmetry."""
    ss = single_support(plan.stance)
    starts = np.flatnonzero(ss[1:] & ~ss[:-1]) + 1
    ends = np.flatnonzero(~ss[1:] & ss[:-1]) + 1  # first double-support sample: the state single support ends in
    assert len(starts) == len(ends) == 4
    forward = np.asarray(robot.FORWARD, dtype=float)
    left = np.cross([0.0, 0.0, 1.0], forward)
    for k0, k1 in zip(starts[1:], ends[1:], strict=True):
        pivot = plan.feet[k0, np.argmax(plan.stance[k0])]
        offset0, offset1 = plan.com[k0] - pivot, plan.com[k1] - pivot
        assert offset0 @ forward < 0 < offset1 @ forward
        assert offset0 @ forward == pytest.approx(-(offset1 @ forward), abs=1e-9)
        assert offset0 @ left == pytest.approx(offset1 @ left, abs=1e-9)
        assert plan.com_vel[k0] @ forward == pytest.approx(plan.com_vel[k1] @ forward, abs=1e-9)
        assert plan.com_vel[k0] @ left == pytest.approx(-(plan.com_vel[k1] @ left), abs=1e-9)


def test_extends_periodically(reference):
    """The reference repeats with a stride per period, continuously, past any episode length."""
    long = reference.extended(10_000)
    assert len(long) == 10_000
    k0, period = reference.periodic_start, reference.period
    np.testing.assert_allclose(long.com[k0 + period : k0 + 2 * period], long.com[k0 : k0 + period] + reference.stride)
    np.testing.assert_allclose(long.qpos[k0 + period :, 7:], long.qpos[k0 : len(long) - period, 7:])
    np.testing.assert_allclose(long.feet[k0 + period : k0 + 2 * period], long.feet[k0 : k0 + period] + reference.stride)
    np.testing.assert_allclose(long.qpos[k0 + period :, :3], long.qpos[k0 : len(long) - period, :3] + reference.stride)
    step = np.abs(np.diff(long.com, axis=0)).max()
    assert step < 1.0 * DT  # no jump at any wrap: under 1 m/s between samples
    assert long.com[-1, 1] > 30 * 0.35  # keeps walking forward
    for bad in (0, -5, 2.5, True):
        with pytest.raises(ValueError, match="positive number of samples"):
            reference.extended(bad)


def test_phase_starts_each_period_at_zero(reference):
    """The gait phase is 0 where the periodic part starts and repeats, pi halfway through a period."""
    k0, period = reference.periodic_start, reference.period
    np.testing.assert_allclose(reference.phase([k0, k0 + period // 2, k0 + period, k0 + 3 * period]), [0, np.pi, 0, 0])
    assert 0 <= reference.phase(k0 - 1) < 2 * np.pi
    assert reference.phase([]).size == 0
    for bad in ("a", np.nan, 2.5, True, [1.0, 2.0]):  # NaN and floats gave a phase of no sample
        with pytest.raises(ValueError, match="k must be integer sample indices"):
            reference.phase(bad)


def test_reference_arrays_are_read_only(bh_model, reference):
    """A reference, shared by every env of the process, cannot be changed in place, nor its extension."""
    shared = generate_reference(bh_model, robot.BIPED_SPEC, GaitParameters(), DT)
    assert generate_reference(bh_model, robot.BIPED_SPEC, GaitParameters(), DT) is shared
    for trajectory in (shared, reference, shared.extended(100), shared.extended(2000)):
        for name in ("com", "feet", "qpos", "stance", "stride"):
            with pytest.raises(ValueError, match="read-only"):
                getattr(trajectory, name)[0] += 1


def test_gait_parameters_hold_plain_values(bh_model):
    """NumPy scalars and integers become floats: equal gaits compare, hash and fingerprint alike."""
    given = GaitParameters(step_length=np.float32(0.25), single_support=np.int64(1), swing_height=0)
    plain = GaitParameters(step_length=float(np.float32(0.25)), single_support=1.0, swing_height=0.0)
    assert given == plain and hash(given) == hash(plain)
    assert _key(bh_model, robot.BIPED_SPEC, given, DT) == _key(bh_model, robot.BIPED_SPEC, plain, DT)
    assert all(type(value) is float for value in dataclasses.astuple(given))


def test_cache_equals_regeneration(bh_model, reference):
    """The shipped cache for the default gait is what the code generates now."""
    path = CACHE_DIR / f"{_key(bh_model, robot.BIPED_SPEC, GaitParameters(), DT)}.npz"
    assert path.is_file(), "stale cache: run `python -m bh_dyn_env.reference --rebuild-cache`"
    cached = ReferenceTrajectory.load(path)
    for name in ("com", "feet", "qpos", "stance", "stride"):
        np.testing.assert_allclose(getattr(cached, name), getattr(reference, name), atol=1e-9, err_msg=name)
    assert (cached.periodic_start, cached.period, cached.dt) == (reference.periodic_start, reference.period, DT)


def test_fresh_generation_leaves_the_cache_alone(bh_model, reference):
    """A fresh generation (``use_cache=False``) is not what later cached calls return: those keep
    the shipped reference, as in any other process, even where a platform's floating point differs."""
    cached = generate_reference(bh_model, robot.BIPED_SPEC, GaitParameters(), DT)
    assert cached is not reference
    shipped = ReferenceTrajectory.load(CACHE_DIR / f"{cached.key}.npz")
    np.testing.assert_array_equal(cached.qpos, shipped.qpos)
    assert generate_reference(bh_model, robot.BIPED_SPEC, GaitParameters(), DT) is cached


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"single_support": -0.8}, "single_support"),
        ({"double_support": 0.0}, "double_support"),
        ({"step_length": float("nan")}, "step_length"),
        ({"com_height": -1.0}, "com_height"),
        ({"step_width": "wide"}, "step_width"),
        ({"com_height": "0.8"}, "com_height"),
        ({"swing_height": None}, "swing_height"),
    ],
)
def test_bad_gait_parameters_raise(changes, message):
    """Bad gait parameters raise a ValueError naming the parameter and the value it was given."""
    with pytest.raises(ValueError, match=message) as raised:
        GaitParameters(**changes)
    (value,) = changes.values()
    assert f"got {value!r}" in str(raised.value)


@pytest.mark.parametrize(
    "arguments, message",
    [
        ({"dt": "0.01"}, "dt must be a positive number, got '0.01'"),
        ({"dt": DT, "home": ["standing"]}, "home"),
        ({"use_cache": "no"}, "use_cache"),
        ({"gait": {"stride": 0.3}}, "gait has no parameter stride"),
        ({"gait": {1: 0.3, "stride": 0.3}}, "gait has no parameter 1, stride"),  # sorted() raised a TypeError
        ({"model": "scene.xml"}, "model must be a mujoco.MjModel, got str"),  # pybind's TypeError before
    ],
)
def test_bad_reference_arguments_raise(bh_model, arguments, message):
    """A non-numeric sampling period or home posture, a non-bool cache flag, an unknown gait field or a model that
    is none is named."""
    arguments = {"model": bh_model, "spec": robot.BIPED_SPEC, "gait": GaitParameters(), "use_cache": False, **arguments}
    with pytest.raises(ValueError, match=message):
        generate_reference(**arguments)


def test_gait_dict_changes_the_default_gait(bh_model):
    """A dict of gait fields, as YAML configs give, means the paper's gait with those fields changed."""
    from_dict = generate_reference(bh_model, robot.BIPED_SPEC, {"step_length": 0.2}, DT)
    assert from_dict is generate_reference(bh_model, robot.BIPED_SPEC, GaitParameters(step_length=0.2), DT)


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"root_body": None}, "root_body"),  # MuJoCo's name look-up crashed the interpreter on None
        ({"feet": (None, "left_sole")}, "feet"),
        ({"feet": ("right_sole",)}, "feet"),
        ({"feet": "right_sole"}, "feet"),
        ({"leg_joints": ()}, "leg_joints"),
        ({"leg_joints": (None,)}, "leg_joints"),
        ({"forward": (0.0, 0.0, 0.0)}, "forward"),
        ({"forward": (0.0, 1.0, 1.0)}, "forward"),  # not horizontal
        ({"forward": (0.0, 2.0, 0.0)}, "forward"),  # would double the forward reward
        ({"forward": (True, 0, 0)}, "forward"),
        ({"keyframe": 3}, "keyframe"),
    ],
)
def test_bad_biped_spec_fields_raise(changes, message):
    """A biped spec refuses names that are not names, a foot count other than two and a bad direction."""
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(robot.BIPED_SPEC, **changes)


def test_biped_spec_holds_plain_tuples():
    """Lists and arrays become tuples of str and float, so the spec hashes and goes into the cache key."""
    spec = dataclasses.replace(robot.BIPED_SPEC, feet=["right_sole", "left_sole"], forward=np.array([0.0, 1.0, 0.0]))
    assert spec == robot.BIPED_SPEC and hash(spec) == hash(robot.BIPED_SPEC)
    assert type(spec.forward[0]) is float


@pytest.mark.parametrize(
    "setting, message",
    [
        ({"max_step": -0.5}, "max_step"),  # stepped away from the target
        ({"damping": -1.0}, "damping"),
        # Accepted before, and the solve then raised NumPy's LinAlgError: "Singular matrix".
        ({"damping": 0.0}, "damping must be a number of at least 1e-12"),
        ({"damping": 1e-30}, "damping must be a number of at least 1e-12"),
        ({"tolerance": float("nan")}, "tolerance"),
        ({"max_iterations": 0}, "max_iterations"),
        ({"max_iterations": 2.5}, "max_iterations"),
    ],
)
def test_bad_ik_settings_raise(bh_model, setting, message):
    """IK settings that would make the solver step away, leave its orientation task singular (no damping)
    or never run are named."""
    from bh_dyn_env.reference.ik import WholeBodyIK

    with pytest.raises(ValueError, match=message):
        WholeBodyIK(bh_model, robot.BIPED_SPEC, **setting)


@pytest.mark.parametrize(
    "argument, value, message",
    [
        ("qpos", np.zeros(5), "qpos must be a finite array of shape ({nq},), got shape (5,)"),
        ("com", [0.0, 0.0, float("nan")], "com must be a finite array of shape (3,)"),
        ("feet", np.zeros(3), "feet must be a finite array of shape (2, 3), got shape (3,)"),
        ("feet_quat", "flat", "feet_quat must be a finite array of shape (2, 4), got 'flat'"),
        ("feet_quat", np.zeros((2, 4)), "feet_quat must hold non-zero quaternions"),
        ("feet_quat", [[1.0, 0.0, 0.0, 0.0], [0.0, 1e-20, 0.0, 0.0]], "feet_quat must hold non-zero quaternions"),
        ("com", np.ma.masked_greater([0.0, 0.0, 9.0], 1.0), "com has masked entries"),
    ],
)
def test_bad_ik_targets_raise(bh_model, argument, value, message):
    """A posture or target of another shape, not finite or a quaternion MuJoCo takes for zero (a norm below
    mjMINVAL, which counted every orientation as reached) is named; a NaN target gave a NaN posture without a
    word."""
    from bh_dyn_env.reference.ik import WholeBodyIK

    ik, home = WholeBodyIK(bh_model, robot.BIPED_SPEC), home_qpos(bh_model, robot.BIPED_SPEC)
    com, feet, quats = ik.frame_poses(home)
    arguments = {"qpos": home, "com": com, "feet": feet, "feet_quat": quats, argument: value}
    with pytest.raises(ValueError, match=re.escape(message.format(nq=bh_model.nq))):
        ik.solve(**arguments)


def test_ik_and_generation_name_a_model_spec_or_home_they_cannot_use(bh_model):
    """The IK names a model or spec of another type (pybind's TypeError and an AttributeError named neither), and
    the IK and generation a posture whose root quaternion MuJoCo takes for zero (the reference stored it as
    given); a tiny one MuJoCo normalises passes."""
    from bh_dyn_env.reference.ik import WholeBodyIK

    with pytest.raises(ValueError, match="model must be a mujoco.MjModel, got str"):
        WholeBodyIK("scene.xml", robot.BIPED_SPEC)
    for spec in (None, dataclasses.asdict(robot.BIPED_SPEC)):
        with pytest.raises(ValueError, match="spec must be a BipedSpec, got"):
            WholeBodyIK(bh_model, spec)
    ik, home = WholeBodyIK(bh_model, robot.BIPED_SPEC), home_qpos(bh_model, robot.BIPED_SPEC)
    home[3:7] = (0.0, 1e-20, 0.0, 0.0)  # MuJoCo reads a norm below mjMINVAL as the identity
    with pytest.raises(ValueError, match=re.escape("home's root quaternion (home[3:7]) must not be zero")):
        generate_reference(bh_model, robot.BIPED_SPEC, GaitParameters(), DT, home=home, use_cache=False)
    for method in (ik.frame_poses, lambda qpos: ik.solve(qpos, *ik.frame_poses(home_qpos(bh_model, ik.spec)))):
        with pytest.raises(ValueError, match=re.escape("qpos's root quaternion (qpos[3:7]) must not be zero")):
            method(home)
    home[3:7] = (0.0, 1e-9, 0.0, 0.0)  # tiny, but a rotation to MuJoCo
    ik.frame_poses(home)


def test_foot_frames_are_sites_sphere_geoms_or_bodies(bh_model):
    """A foot frame is looked up as a site, a colliding sphere geom (its centre, standing its radius high) or a body;
    a geom of another shape has no point that stays on the floor as the foot tilts, and is refused by name, and a
    sphere that touches nothing (a visual ball) leaves the frame to its body."""
    from bh_dyn_env.reference.ik import FootFrame

    assert (FootFrame(bh_model, "right_sole").kind, FootFrame(bh_model, "right_sole").height) == (
        mujoco.mjtObj.mjOBJ_SITE,
        0.0,
    )
    assert FootFrame(bh_model, "right_foot").kind == mujoco.mjtObj.mjOBJ_BODY  # a box geom and a body of that name
    with pytest.raises(ValueError, match="foot frame 'pelvis' is a geom that is not a colliding sphere"):
        FootFrame(bh_model, "pelvis")  # a box geom alone
    spec = mujoco.MjSpec.from_file(str(robot.SCENE_XML))
    spec.body("right_foot").add_geom(name="ball", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.03, 0, 0])
    spec.geom("left_foot").name = "left_sole_box"
    ankle = {"type": mujoco.mjtGeom.mjGEOM_SPHERE, "size": [0.02, 0, 0], "contype": 0, "conaffinity": 0}
    spec.body("left_foot").add_geom(name="left_foot", **ankle)
    model = spec.compile()
    ball = FootFrame(model, "ball")
    assert (ball.kind, ball.height) == (mujoco.mjtObj.mjOBJ_GEOM, 0.03)
    assert FootFrame(model, "left_foot").kind == mujoco.mjtObj.mjOBJ_BODY  # a visual ball of that name is no foot
    with pytest.raises(ValueError, match="foot frame 'nowhere' is neither a site, a colliding sphere geom nor a body"):
        FootFrame(bh_model, "nowhere")


def test_ik_target_quaternions_of_any_norm(bh_model):
    """Target orientations are quaternions up to their norm, as in MuJoCo: a scaled one solves to the same
    posture, and the caller's array is left as it was."""
    from bh_dyn_env.reference.ik import WholeBodyIK

    ik, home = WholeBodyIK(bh_model, robot.BIPED_SPEC), home_qpos(bh_model, robot.BIPED_SPEC)
    posture = home.copy()
    posture[ik.joint_qpos] += 0.05
    com, feet, quats = ik.frame_poses(posture)
    scaled = 3.0 * quats
    np.testing.assert_allclose(ik.solve(home, com, feet, scaled)[0], ik.solve(home, com, feet, quats)[0], atol=1e-9)
    np.testing.assert_array_equal(scaled, 3.0 * quats)


def with_invalid_deflate(path: Path, member: str) -> bytes:
    """The bytes of the archive at ``path`` with ``member``'s compressed stream starting with an invalid block."""
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as archive:
        offset = archive.getinfo(member).header_offset
    name_length, extra_length = struct.unpack("<HH", data[offset + 26 : offset + 30])  # the local file header
    start = offset + 30 + name_length + extra_length
    data[start : start + 4] = b"\xff\xff\xff\xff"
    return bytes(data)


def test_save_writes_the_named_file_and_load_names_a_foreign_one(reference, tmp_path):
    """save writes the path it is given (NumPy would append .npz); load refuses other files by name."""
    path = tmp_path / "walk.ref"
    reference.save(path)
    assert path.is_file() and not (tmp_path / "walk.ref.npz").exists()
    np.testing.assert_array_equal(ReferenceTrajectory.load(path).qpos, reference.qpos)
    assert [p.name for p in tmp_path.iterdir()] == ["walk.ref"]  # no partial file left beside it
    (tmp_path / "notes.txt").write_text("not an archive")
    np.savez(tmp_path / "other.npz", values=np.zeros(3))
    (tmp_path / "cut.npz").write_bytes(path.read_bytes()[:2000])  # an interrupted write: BadZipFile before
    (tmp_path / "empty.npz").write_bytes(b"")  # EOFError before
    (tmp_path / "flipped.npz").write_bytes(with_invalid_deflate(path, "qpos.npy"))  # zlib.error before
    for foreign in ("notes.txt", "other.npz", "cut.npz", "empty.npz", "flipped.npz"):
        with pytest.raises(ValueError, match=f"{foreign} is not a trajectory"):
            ReferenceTrajectory.load(tmp_path / foreign)


def test_an_interrupted_save_leaves_the_earlier_file(reference, tmp_path, monkeypatch):
    """save writes beside the path and renames: a save that fails midway leaves the file it would replace."""
    path = tmp_path / "walk.npz"
    reference.save(path)

    def fail_midway(file, **arrays):
        file.write(b"PK\x03\x04 half an archive")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", fail_midway)
    with pytest.raises(OSError, match="disk full"):
        reference.save(path)
    np.testing.assert_array_equal(ReferenceTrajectory.load(path).qpos, reference.qpos)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.npz"]  # the half archive is gone too


def test_save_onto_a_folder_is_named_and_leaves_nothing(reference, tmp_path):
    """A folder given as the path, or a path in a missing folder, is named before any writing: the save failed at
    the rename and left its partial archive beside the folder."""
    folder = tmp_path / "refs"
    folder.mkdir()
    with pytest.raises(IsADirectoryError, match="refs': it is a folder, name a file"):
        reference.save(folder)
    assert [p.name for p in tmp_path.iterdir()] == ["refs"] and not any(folder.iterdir())
    # A missing folder is named as given: the error named the hidden partial file.
    with pytest.raises(FileNotFoundError, match="no_such/walk.npz': its folder does not exist"):
        reference.save(tmp_path / "no_such" / "walk.npz")


def test_rebuild_removes_stale_files_only_after_writing(tmp_path, monkeypatch):
    """An interrupted --rebuild-cache leaves the old files; a complete one replaces them and drops the stale."""
    import bh_dyn_env
    from bh_dyn_env.reference import __main__ as cli
    from bh_dyn_env.reference import trajectory

    monkeypatch.setattr(cli, "CACHE_DIR", tmp_path)
    (tmp_path / "stale.npz").write_bytes(b"from an older planner")

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    with monkeypatch.context() as during:
        during.setattr(cli, "generate_reference", interrupted)
        with pytest.raises(KeyboardInterrupt):
            cli.rebuild_cache()
    assert (tmp_path / "stale.npz").exists()
    monkeypatch.setattr(bh_dyn_env, "ENV_IDS", ("bh-dyn-v0",))
    written = cli.rebuild_cache()
    assert [p.name for p in tmp_path.iterdir()] == written and len(written) == 1
    assert trajectory.ReferenceTrajectory.load(tmp_path / written[0]).key == written[0].removesuffix(".npz")


def test_a_damaged_cache_file_warns_and_the_reference_is_solved(bh_model, reference, tmp_path, monkeypatch):
    """A truncated shipped file (every make crashed on it) is named in a warning, and the IK solves the reference."""
    from bh_dyn_env.reference import trajectory

    damaged = tmp_path / f"{reference.key}.npz"
    damaged.write_bytes(b"PK\x03\x04 truncated")
    monkeypatch.setattr(trajectory, "_shipped", lambda: {reference.key: damaged})
    monkeypatch.setattr(trajectory, "_memory", {})
    with pytest.warns(UserWarning, match=f"{damaged.name} is not a trajectory.*--rebuild-cache"):
        solved = generate_reference(bh_model, robot.BIPED_SPEC, GaitParameters(), DT)
    np.testing.assert_allclose(solved.qpos, reference.qpos, atol=1e-9)


def test_a_cache_file_of_another_key_warns_and_the_reference_is_solved(bh_model, reference, tmp_path, monkeypatch):
    """A file whose name is not the key it holds (renamed, or copied in by hand) was used as the reference of its
    name: it is named in a warning, and the IK solves the reference."""
    from bh_dyn_env.reference import trajectory

    other = generate_reference(bh_model, robot.BIPED_SPEC, GaitParameters(step_length=0.3), DT, use_cache=False)
    misnamed = tmp_path / f"{reference.key}.npz"
    other.save(tmp_path / "other.npz")
    (tmp_path / "other.npz").rename(misnamed)
    monkeypatch.setattr(trajectory, "_shipped", lambda: {reference.key: misnamed})
    monkeypatch.setattr(trajectory, "_memory", {})
    with pytest.warns(UserWarning, match=f"holds the reference of key {other.key}, not of its name.*--rebuild-cache"):
        solved = generate_reference(bh_model, robot.BIPED_SPEC, GaitParameters(), DT)
    np.testing.assert_allclose(solved.qpos, reference.qpos, atol=1e-9)


def test_the_cache_key_tells_which_element_bears_a_name(bh_model):
    """Two models that differ only in which site is named right_sole had one key, so the second got the first's
    reference, its feet swapped, from the cache (solved afresh it is refused: the right foot is on the left)."""
    spec = mujoco.MjSpec.from_file(str(robot.SCENE_XML))
    right, left = spec.site("right_sole"), spec.site("left_sole")
    right.name, left.name = "swap", "right_sole"
    right.name = "left_sole"
    swapped = spec.compile()
    keys = {_key(model, robot.BIPED_SPEC, GaitParameters(), DT) for model in (swapped, bh_model)}
    assert len(keys) == 2
    with pytest.raises(ValueError, match="the left foot must be on the robot's left"):
        generate_reference(swapped, robot.BIPED_SPEC, GaitParameters(), DT)


def test_phase_durations_must_fit_the_sampling_period(bh_model):
    """Durations that are not whole multiples of dt are refused, naming the parameter, and frame_skip: the
    environment's dt, which a user sets through it alone, was named without it."""
    with pytest.raises(ValueError, match="single_support"):
        generate_reference(bh_model, robot.BIPED_SPEC, GaitParameters(single_support=0.805), DT, use_cache=False)
    with pytest.raises(ValueError, match=r"launch_duration=1.0 .* dt=0.006 \(an environment's dt is frame_skip"):
        gym.make("bh-dyn-v0", frame_skip=3)


def test_feet_on_the_wrong_side_name_forward_and_the_soles(bh_model):
    """Feet that stand the wrong way round for the walking direction name forward and where the soles stand:
    the message blamed the home posture alone, when forward was wrong."""
    backward = dataclasses.replace(robot.BIPED_SPEC, forward=tuple(-v for v in robot.BIPED_SPEC.forward))
    with pytest.raises(ValueError, match=r"as seen facing forward=\[-?0.0, -1.0, -?0.0\].*check forward, or the order"):
        generate_reference(bh_model, backward, GaitParameters(), DT, use_cache=False)


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"single_support": 1e300}, "span .* s, more samples"),  # an OverflowError from cosh before
        ({"launch_duration": 1e200}, "span .* s, more samples"),  # NumPy's "Maximum allowed dimension exceeded"
        ({"gravity": 1e300}, "single_support=0.8 s lasts .* LIPM time constants"),  # an OverflowError
        ({"com_height": 1e300}, "single_support=0.8 s lasts .* LIPM time constants"),  # a ZeroDivisionError
        ({"single_support": 14.51}, "lasts 50.5 LIPM time constants"),  # just past the bound of 50
        ({"launch_duration": (1_000_000 - 4 * 100 + 1) * DT}, "span 10000 s, more samples of dt=0.01"),  # one too many
    ],
)
def test_gaits_the_pendulum_cannot_plan_are_named(plan, changes, message):
    """Durations or heights beyond the closed form's range name the gait parameters, not a math error."""
    with pytest.raises(ValueError, match=message):
        plan_gait(GaitParameters(**changes), DT, plan.com[0], plan.feet[0], np.array(robot.FORWARD))


def test_plan_sizes_at_the_limit(plan):
    """A plan of exactly MAX_PLAN_SAMPLES samples is planned; a dt so small that its count of samples
    overflows as a float or an integer (an OverflowError from the message before) is named."""
    home = (plan.com[0], plan.feet[0], np.array(robot.FORWARD))
    gait = GaitParameters(launch_duration=(1_000_000 - 4 * 100) * DT)
    assert len(plan_gait(gait, DT, *home).com) == 1_000_000
    for dt in (1e-308, 5e-324):
        with pytest.raises(ValueError, match=f"more samples of dt={dt} than"):
            plan_gait(GaitParameters(), dt, *home)


@pytest.mark.parametrize(
    "argument, value, message",
    [
        ("gait", {"step_length": 0.3}, "gait must be a GaitParameters"),
        ("dt", 0.0, "dt must be a positive number"),
        ("home_com", [np.nan, 0.0, 0.8], "home_com must be a finite array of shape"),
        ("home_feet", np.zeros((3, 3)), "home_feet must be a finite array of shape"),
        ("forward", [1.0, 0.0, 1.0], "forward must be a nonzero horizontal vector"),
        ("forward", "ahead", "forward must be a finite array"),
        ("forward", [0.0, 0.0, 0.0], "forward must be a nonzero horizontal vector"),  # planned NaN
    ],
)
def test_bad_plan_arguments_raise(plan, argument, value, message):
    """plan_gait, public for custom planners, names a bad argument (a NaN home CoM used to plan NaN)."""
    arguments = {"gait": GaitParameters(), "dt": DT, "home_com": plan.com[0], "home_feet": plan.feet[0]}
    arguments = {**arguments, "forward": np.array(robot.FORWARD), argument: value}
    with pytest.raises(ValueError, match=message):
        plan_gait(**arguments)


def test_home_soles_at_two_heights_are_named(bh_model, plan):
    """The plan is for flat ground: home soles at two heights are named, by plan_gait and by generation from
    such a home. Both soles were planned at their mean height, so the reference did not start from home."""
    raised = plan.feet[0].copy()
    raised[1, 2] += 0.05
    with pytest.raises(ValueError, match=r"home soles must stand at one height.*z=0.05\d* m \(left\)"):
        plan_gait(GaitParameters(), DT, plan.com[0], raised, np.array(robot.FORWARD))
    home = home_qpos(bh_model, robot.BIPED_SPEC)
    home[bh_model.joint("right_knee").qposadr[0]] += 0.05  # lifts the right sole by a few mm
    with pytest.raises(ValueError, match="home soles must stand at one height"):
        generate_reference(bh_model, robot.BIPED_SPEC, GaitParameters(), DT, home=home, use_cache=False)


def test_a_home_com_below_the_soles_is_named(plan):
    """With com_height None the plan keeps the home CoM height, which must be above the soles."""
    sunk = plan.com[0] - [0.0, 0.0, 1.0]
    with pytest.raises(ValueError, match="the CoM must be above the soles"):
        plan_gait(GaitParameters(com_height=None), DT, sunk, plan.feet[0], np.array(robot.FORWARD))


def test_unreachable_steps_raise(bh_model):
    """Steps beyond the legs' reach raise an IKError (a ValueError) that says when the IK failed and what to
    change."""
    with pytest.raises(IKError, match=r"cannot reach the planned CoM and feet at t=\d+\.\d{3} s .*reduce step_length"):
        generate_reference(bh_model, robot.BIPED_SPEC, GaitParameters(step_length=1.2), DT, use_cache=False)


def test_a_swing_too_low_is_not_told_to_go_lower(bh_model):
    """A swing foot kept on the floor is out of reach too (the swing knee and ankle meet their limits); the error
    told users to reduce swing_height, which was already 0, and a higher swing is what reaches."""
    with pytest.raises(IKError, match="reduce step_length or step_width, or change swing_height or com_height"):
        generate_reference(bh_model, robot.BIPED_SPEC, GaitParameters(swing_height=0.0), DT, use_cache=False)
    generate_reference(bh_model, robot.BIPED_SPEC, GaitParameters(swing_height=0.05), DT, use_cache=False)


def test_a_failure_before_the_first_step_names_the_home_posture_too(bh_model):
    """A home posture the IK cannot hold fails before the first step, and the error names it beside the gait's
    parameters (it asked for shorter steps only); a failure in the walk does not."""
    straight = np.zeros(bh_model.nq)
    straight[3] = 1.0  # upright, straight-legged, the waist on the floor
    with pytest.raises(IKError, match="or check the home posture: the feet still stand where it puts them"):
        generate_reference(bh_model, robot.BIPED_SPEC, GaitParameters(), DT, home=straight)
    with pytest.raises(IKError) as raised:
        generate_reference(bh_model, robot.BIPED_SPEC, GaitParameters(step_length=1.2), DT, use_cache=False)
    assert "home posture" not in str(raised.value)


def test_tracker_measures_joints_in_the_given_order(bh_model):
    """Joints in any order (non-consecutive qpos addresses) are measured live, in that order."""
    joints = robot.ACTUATED_JOINTS[::-1][:5] + robot.ACTUATED_JOINTS[:2]
    data = mujoco.MjData(bh_model)
    tracker = ReferenceTracker(bh_model, data, robot.BIPED_SPEC, joints, GaitParameters(), 0.01)
    addresses = [bh_model.joint(name).qposadr[0] for name in joints]
    feet = [bh_model.site(name).id for name in robot.BIPED_SPEC.feet]
    root = bh_model.body(robot.BIPED_SPEC.root_body).id
    rng = np.random.default_rng(0)
    for _ in range(3):
        data.qpos[7:] = rng.uniform(-0.3, 0.3, bh_model.nq - 7)
        mujoco.mj_forward(bh_model, data)
        expected = np.concatenate([data.subtree_com[root], data.site_xpos[feet].ravel(), data.qpos[addresses]])
        np.testing.assert_array_equal(tracker.measure(), expected)


def test_a_tracker_names_joints_and_data_it_cannot_measure(bh_model):
    """ReferenceTracker, public for other bipeds, checks its joints as the wrapper did, and refuses the
    simulation of another model: it measured that model's bodies and qpos as this one's."""
    bad_joints = [
        ("right_hip_roll", "non-empty sequence of joint names"),  # a str: its letters were looked up as joints
        ((), "non-empty sequence of joint names"),  # an IndexError before
        (None, "non-empty sequence of joint names"),
        (("right_knee", "right_knee"), "must be distinct"),
        (("root",), "'root' is a free joint"),  # tracked qpos[0], the waist's x, as an angle
        (("right_knee", "nose"), "no joint named nose"),
    ]
    for joints, message in bad_joints:
        with pytest.raises(ValueError, match=message):
            ReferenceTracker(bh_model, mujoco.MjData(bh_model), robot.BIPED_SPEC, joints, GaitParameters(), DT)
    with pytest.raises(ValueError, match="model must be a mujoco.MjModel, got str"):  # pybind's TypeError before
        ReferenceTracker("scene.xml", None, robot.BIPED_SPEC, robot.ACTUATED_JOINTS, GaitParameters(), DT)
    humanoid_data = mujoco.MjData(humanoid_model.build_model())
    for data, message in ((None, "data must be a mujoco.MjData, got NoneType"), (humanoid_data, "not of the tracker")):
        with pytest.raises(ValueError, match=message):
            ReferenceTracker(bh_model, data, robot.BIPED_SPEC, robot.ACTUATED_JOINTS, GaitParameters(), DT)


def test_trajectories_compare_by_value(reference, tmp_path):
    """A saved and loaded trajectory equals the one saved and hashes alike (== raised NumPy's ambiguous-truth
    error before); a shorter one, or one of other samples, does not."""
    reference.save(tmp_path / "walk.npz")
    loaded = ReferenceTrajectory.load(tmp_path / "walk.npz")
    assert loaded == reference and hash(loaded) == hash(reference) and loaded is not reference
    moved = dataclasses.replace(reference, com=reference.com + 1e-9)
    assert reference.extended(100) != reference and moved != reference and reference != "a reference"


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"period": 0}, "period must be an integer of at least 1, got 0"),  # a NaN phase, an IndexError
        ({"periodic_start": -1}, "periodic_start must be an integer of at least 0"),
        ({"dt": -1.0}, "dt must be a positive number, got -1.0"),
        ({"root_qpos": 20}, "root_qpos=20 leaves no root position in 21 qpos"),
        ({"key": None}, "key must be a str"),
        ({"com": np.zeros((10, 3))}, r"feet must be an array of floats of shape \(n, 2, 3\)"),  # an IndexError
        ({"com": np.full((500, 3), "0")}, "com must be an array of floats"),
        ({"qpos": np.zeros((500, 21), dtype=int)}, "qpos must be an array of floats"),  # extended() failed on it
        ({"com": np.full((500, 3), np.nan)}, "com must be finite"),
        ({"stance": np.ones((500, 2))}, r"stance must be an array of bools of shape \(n, 2\)"),
        ({"qpos": np.zeros(500)}, r"qpos must be an array of floats of shape \(n, nq\)"),
    ],
)
def test_inconsistent_trajectories_are_named(reference, tmp_path, changes, message):
    """A trajectory whose fields no generation gives (built, or loaded from an edited archive) names the
    field; such ones were accepted and failed later, inside the step or as NaN targets."""
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(reference, **changes)
    edited = {name: getattr(reference, name) for name in ("com", "feet", "qpos", "stance", "stride")}
    meta = {f.name: getattr(reference, f.name) for f in dataclasses.fields(reference) if f.name not in edited}
    meta.update((k, v) for k, v in changes.items() if k in meta)
    edited.update((k, v) for k, v in changes.items() if k in edited)
    np.savez(tmp_path / "edited.npz", meta=json.dumps(meta), **edited)
    with pytest.raises(ValueError, match=f"edited.npz is not a trajectory .*{message}"):
        ReferenceTrajectory.load(tmp_path / "edited.npz")


def test_a_cut_trajectory_extends_only_by_the_one_it_was_cut_from(reference):
    """The first samples of a reference, without a whole period, cannot repeat it: the error says so
    (an IndexError before), while cuts holding the period extend like the reference."""
    with pytest.raises(ValueError, match="of 100 samples holds no whole period .* extend the trajectory it was cut"):
        reference.extended(100).extended(1000)
    whole = reference.extended(reference.periodic_start + reference.period)
    np.testing.assert_array_equal(whole.extended(1000).qpos, reference.extended(1000).qpos)


def test_home_and_replay_name_what_they_cannot_use(bh_model, reference):
    """home_qpos and replay_errors name a model, spec or reference of another kind (pybind's TypeError or an
    AttributeError before)."""
    for model, spec in ((None, robot.BIPED_SPEC), (bh_model, None), (bh_model, {"keyframe": "home"})):
        with pytest.raises(ValueError, match="must be a"):
            home_qpos(model, spec)
    with pytest.raises(ValueError, match="reference must be a ReferenceTrajectory, got NoneType"):
        replay_errors(bh_model, robot.BIPED_SPEC, None)
    nq = humanoid_model.build_model().nq
    humanoid = dataclasses.replace(reference, qpos=np.zeros((len(reference), nq)))
    with pytest.raises(ValueError, match=f"postures of {nq} qpos, the model has 21"):
        replay_errors(bh_model, robot.BIPED_SPEC, humanoid)
