"""The humanoid variants: Gymnasium's Humanoid-v5 model, its LIPM reference and its IK."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from bh_dyn_env.envs import humanoid_model
from bh_dyn_env.reference import IKError, generate_reference, replay_errors
from bh_dyn_env.reference.trajectory import CACHE_DIR, ReferenceTrajectory, _key

DT = 0.015  # Humanoid-v5's frame_skip 5 x timestep 0.003


@pytest.fixture(scope="module")
def model():
    return humanoid_model.build_model()


@pytest.fixture(scope="module")
def reference(model):
    return generate_reference(model, humanoid_model.BIPED_SPEC, humanoid_model.GAIT, DT, use_cache=False)


def test_model_is_gymnasiums_with_a_home(model):
    """The model is Humanoid-v5's, plus a home keyframe that stands on the floor."""
    gym_model = gym.make("Humanoid-v5").unwrapped.model
    for field in ("body_mass", "body_pos", "jnt_range", "actuator_gear", "actuator_ctrlrange", "geom_size"):
        np.testing.assert_array_equal(getattr(model, field), getattr(gym_model, field), err_msg=field)
    assert model.opt.timestep == gym_model.opt.timestep
    assert (model.nsite, model.nkey) == (gym_model.nsite, gym_model.nkey + 1)
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, model.key(humanoid_model.HOME_KEYFRAME).id)
    mujoco.mj_forward(model, d)
    floor = model.geom("floor").id
    touching = {model.geom(c.geom2 if c.geom1 == floor else c.geom1).name for c in d.contact[: d.ncon]}
    assert touching == {"right_foot", "left_foot"}
    assert all(abs(c.dist) < 1e-9 for c in d.contact[: d.ncon])  # touching, not sunk in
    for name in humanoid_model.LEG_JOINTS:  # within the joint ranges, unlike Gymnasium's qpos0
        low, high = model.joint(name).range
        assert low <= d.joint(name).qpos[0] <= high, name
    com, feet = d.subtree_com[1], np.array([d.geom(name).xpos for name in humanoid_model.FOOT_SPHERES])
    assert abs(com[0] - feet[:, 0].mean()) < 0.01  # CoM above the feet


def test_a_model_whose_foot_spheres_are_named_otherwise_is_refused(tmp_path):
    """The reference's foot frames are the spheres named right_foot and left_foot: with other names they fell back
    to the foot bodies without a word, whose planned origins sink 2.5 cm into the floor."""
    xml = (humanoid_model.ASSETS_DIR / humanoid_model.XML_FILE).read_text()
    renamed = tmp_path / "humanoid.xml"
    renamed.write_text(xml.replace('<geom name="right_foot"', '<geom name="rfoot"'))
    with pytest.raises(ValueError, match="the sphere of foot body 'right_foot' must be named 'right_foot', is 'rfoot'"):
        humanoid_model.build_model(renamed)


def test_dynamics_and_observation_are_humanoid_v5s():
    """From the same state and actions, humanoid-lipm-v0 and Humanoid-v5 move and observe alike."""
    ours, theirs = gym.make("humanoid-lipm-v0"), gym.make("Humanoid-v5")
    ours.reset(seed=0)
    theirs.reset(seed=0)
    theirs.unwrapped.set_state(ours.unwrapped.data.qpos.copy(), ours.unwrapped.data.qvel.copy())
    rng = np.random.default_rng(0)
    for _ in range(10):
        action = rng.uniform(-0.4, 0.4, 17).astype(np.float32)
        obs_ours, *_ = ours.step(action)
        obs_theirs, *_ = theirs.step(action)
        np.testing.assert_array_equal(obs_ours, obs_theirs)


def test_ik_replay_matches_targets(model, reference):
    """Replayed kinematically, the foot spheres' centres and the CoM lie within 1e-5 m of their targets."""
    worst_foot, worst_com = replay_errors(model, humanoid_model.BIPED_SPEC, reference)
    assert worst_foot < 1e-5 and worst_com < 1e-5


def test_joint_targets_within_limits(model, reference):
    """Every leg-joint target lies inside its range; abdomen and arms keep their home angles."""
    for name in humanoid_model.LEG_JOINTS:
        joint = model.joint(name)
        q = reference.qpos[:, joint.qposadr[0]]
        low, high = joint.range
        assert low <= q.min() and q.max() <= high, name
    legs = [model.joint(name).qposadr[0] for name in humanoid_model.LEG_JOINTS]
    others = np.setdiff1d(np.arange(7, model.nq), legs)
    np.testing.assert_array_equal(reference.qpos[:, others], reference.qpos[:1, others].repeat(len(reference), 0))


def test_reference_walks_the_gait(model, reference):
    """From home, the reference walks forward along +x at step_length per step, the foot spheres' centres a
    radius above the floor in stance."""
    np.testing.assert_allclose(reference.qpos[0], model.key(humanoid_model.HOME_KEYFRAME).qpos, atol=1e-9)
    gait = humanoid_model.GAIT
    np.testing.assert_allclose(reference.stride, [2 * gait.step_length, 0.0, 0.0])
    stance = reference.stance
    radius = model.geom(humanoid_model.FOOT_SPHERES[0]).size[0]
    np.testing.assert_allclose(reference.feet[stance][:, 2], radius, atol=1e-12)
    swing = reference.feet[~stance][:, 2] - radius
    assert swing.max() == pytest.approx(gait.swing_height, rel=0.05)
    walking = reference.com[reference.periodic_start :, 2]
    np.testing.assert_allclose(walking, gait.com_height, atol=1e-12)


@pytest.mark.parametrize("on_gymnasiums_model", [False, True])
def test_stance_feet_touch_the_floor_without_sinking_in(model, on_gymnasiums_model):
    """Replayed kinematically, each stance foot's sphere touches the floor, however far the 4-joint leg tilts it.
    The reference targeted a point fixed on the sphere's bottom at home, which sank up to 9 mm into the floor as
    the foot tilted (20 mm with the foot bodies on Gymnasium's own model)."""
    if on_gymnasiums_model:
        with gym.make("Humanoid-v5") as env:
            model, spec = env.unwrapped.model, humanoid_model.GYMNASIUM_SPEC
        home = humanoid_model.home_posture(model)
    else:
        spec, home = humanoid_model.BIPED_SPEC, None
    reference = generate_reference(model, spec, humanoid_model.GAIT, DT, use_cache=False, home=home)
    d = mujoco.MjData(model)
    spheres = [model.geom(name) for name in humanoid_model.FOOT_SPHERES]
    bottoms = np.empty((len(reference), 2))
    tilts = np.empty((len(reference), 2))
    for k, qpos in enumerate(reference.qpos):
        d.qpos[:] = qpos
        mujoco.mj_kinematics(model, d)
        bottoms[k] = [d.geom_xpos[g.id, 2] - g.size[0] for g in spheres]
        tilts[k] = [d.geom_xmat[g.id, 8] for g in spheres]  # cosine of the foot's tilt from upright
    np.testing.assert_allclose(bottoms[reference.stance], 0.0, atol=1e-9)
    assert (bottoms >= -1e-9).all()
    assert np.degrees(np.arccos(tilts[reference.stance].min())) > 10  # the feet do tilt: the test bites


def test_reference_repeats_without_jumps(reference):
    """The period ends in the posture it starts from, one stride on: the extension has no jump.

    The legs' redundant joints are set by the foot orientations, not by the solver's history,
    so the same targets give the same posture.
    """
    start, end = reference.periodic_start - 1, len(reference) - 1
    np.testing.assert_allclose(reference.qpos[end, 7:], reference.qpos[start, 7:], atol=1e-9)
    np.testing.assert_allclose(reference.qpos[end, :3], reference.qpos[start, :3] + reference.stride, atol=1e-9)
    long = reference.extended(len(reference) + 1).qpos
    wrap = np.abs(long[end + 1, 7:] - long[end, 7:]).max()
    entry = np.abs(reference.qpos[start + 1, 7:] - reference.qpos[start, 7:]).max()
    assert wrap == pytest.approx(entry, abs=1e-9)


def test_cache_equals_regeneration(model, reference):
    """The shipped cache for humanoid-lipm-v0's default gait is what the code generates now."""
    path = CACHE_DIR / f"{_key(model, humanoid_model.BIPED_SPEC, humanoid_model.GAIT, DT)}.npz"
    assert path.is_file(), "stale cache: run `python -m bh_dyn_env.reference --rebuild-cache`"
    cached = ReferenceTrajectory.load(path)
    for name in ("com", "feet", "qpos", "stance", "stride"):
        np.testing.assert_allclose(getattr(cached, name), getattr(reference, name), atol=1e-9, err_msg=name)


def test_env_uses_the_reference(reference):
    """The env starts at home and reports the reference's sample of each step in info."""
    env = gym.make("humanoid-lipm-v0", reset_noise_scale=0.0)
    _, info = env.reset(seed=0)
    np.testing.assert_array_equal(env.unwrapped.data.qpos, reference.qpos[0])
    for k in range(1, 6):
        _, _, _, _, info = env.step(np.zeros(17, dtype=np.float32))
        np.testing.assert_allclose(info["reference_com"], reference.com[k], atol=1e-9)
        np.testing.assert_allclose(info["reference_feet"], reference.feet[k], atol=1e-9)


def test_gait_keyword_changes_the_humanoid_gait():
    """A dict of gait fields changes the humanoid's default gait, not bh-dyn-v0's."""
    env = gym.make("humanoid-lipm-v0", gait={"step_length": 0.25})
    assert env.unwrapped.gait == humanoid_model.GAIT.replace(step_length=0.25)
    np.testing.assert_allclose(env.unwrapped.reference.stride, [0.5, 0.0, 0.0])


def test_gait_durations_must_fit_the_control_period():
    """bh-dyn-v0's 0.8 s single support is not a whole number of 0.015 s steps: the error names it."""
    with pytest.raises(ValueError, match="single_support"):
        gym.make("humanoid-lipm-v0", gait={"single_support": 0.8})


def test_unreachable_gait_raises(model):
    """Steps beyond the 4-DOF legs' reach raise an IKError that says when the IK failed and what to change."""
    with pytest.raises(IKError, match=r"cannot reach the planned CoM and feet at t=\d+\.\d{3} s .*reduce step_length"):
        generate_reference(
            model, humanoid_model.BIPED_SPEC, humanoid_model.GAIT.replace(step_length=0.8), DT, use_cache=False
        )


def test_bad_xml_file_is_named(tmp_path):
    """A missing file, or a model without the humanoid's feet, gives a ValueError naming the problem."""
    with pytest.raises(ValueError, match="xml_file"):
        gym.make("humanoid-lipm-v0", xml_file="no_such_humanoid.xml")
    path = tmp_path / "footless.xml"
    path.write_text('<mujoco><worldbody><body name="torso"><freejoint/><geom size="0.1"/></body></worldbody></mujoco>')
    with pytest.raises(ValueError, match="right_hip_y"):
        gym.make("humanoid-lipm-v0", xml_file=str(path))
