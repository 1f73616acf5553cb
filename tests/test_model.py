"""The MJCF model against Table II and the robot facts, and the stand test."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from bh_dyn_env import robot
from bh_dyn_env.evaluation import hold_policy

# Table II: peak torque (N m) per joint of a leg, in Table II's order.
TABLE_II_TORQUE = {
    "hip_roll": 40,
    "hip_yaw": 25,
    "hip_pitch": 25,
    "knee": 25,
    "knee_passive": 25,
    "ankle_roll": 15,
    "ankle_pitch": 15,
}


def test_table_ii_structure(bh_model):
    """18 bodies with the world, a free waist, 14 hinges and actuators in Table II's order."""
    m = bh_model
    assert m.nbody == 18 and m.nq == 21 and m.nv == 20 and m.nu == 14
    root = m.body(robot.ROOT_BODY)
    assert m.jnt_type[root.jntadr[0]] == mujoco.mjtJoint.mjJNT_FREE
    names = [m.actuator(i).name for i in range(m.nu)]
    expected = [f"{side}_{joint}" for side in ("right", "left") for joint in TABLE_II_TORQUE]
    assert names == expected
    for i, name in enumerate(names):
        joint = m.joint(m.actuator_trnid[i, 0])
        assert joint.name == name and m.jnt_type[joint.id] == mujoco.mjtJoint.mjJNT_HINGE
        peak = TABLE_II_TORQUE[name.split("_", 1)[1]]
        low, high = m.actuator_ctrlrange[i] * m.actuator_gear[i, 0]
        assert (low, high) == (-peak, peak), name


def test_robot_facts(bh_model):
    """Mass, timestep, elastic passive knees (the card's spring and damping), box feet with sole sites at their
    bottom."""
    m = bh_model
    assert m.body_subtreemass[m.body(robot.ROOT_BODY).id] == pytest.approx(33.1)
    assert m.opt.timestep == 0.002
    for side in ("right", "left"):
        passive = m.joint(f"{side}_knee_passive")
        spring_reference = m.qpos_spring[passive.qposadr[0]]
        assert (passive.stiffness[0], spring_reference, passive.damping[0]) == (300.0, 0.0, 1.0)
        assert passive.armature[0] == m.joint(f"{side}_knee").armature[0] == 0.1
        foot = m.geom(f"{side}_foot")
        assert foot.type[0] == mujoco.mjtGeom.mjGEOM_BOX
        sole = m.site(f"{side}_sole")
        assert sole.bodyid[0] == foot.bodyid[0]
        np.testing.assert_allclose(sole.pos, foot.pos - [0, 0, foot.size[2]])


def test_home_keyframe_stands_on_floor(bh_model):
    """At home the soles touch the floor flat, nothing penetrates and no robot parts touch."""
    m = bh_model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(robot.HOME_KEYFRAME).id)
    m_margin = mujoco.MjModel.from_xml_path(str(robot.SCENE_XML))
    m_margin.geom_margin[:] = 0.01  # report every pair within 1 cm
    d_margin = mujoco.MjData(m_margin)
    d_margin.qpos[:] = d.qpos
    mujoco.mj_forward(m_margin, d_margin)
    floor = m.geom("floor").id
    assert d_margin.ncon >= 2, "the soles do not reach the floor at home"
    for contact in d_margin.contact[: d_margin.ncon]:
        assert contact.dist >= 0, "penetration at home"
        assert floor in (contact.geom1, contact.geom2), "self-contact at home"
    mujoco.mj_forward(m, d)
    for site in robot.FEET_SITES:
        assert d.site(site).xpos[2] == pytest.approx(0.0, abs=1e-5)
        np.testing.assert_allclose(d.site(site).xmat.reshape(3, 3), np.eye(3), atol=1e-6)


def test_the_legs_collide_with_each_other_not_with_themselves(bh_model):
    """A posture within the joint ranges that crosses the shanks makes a contact between them (the legs
    passed through each other), while a leg's links collide neither with each other nor with the waist."""
    m = bh_model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(robot.HOME_KEYFRAME).id)
    crossed = {
        "right_hip_roll": -0.26, "right_hip_yaw": -0.22, "right_hip_pitch": 0.85, "right_knee": 0.53,
        "right_knee_passive": 0.19, "left_hip_roll": -0.33, "left_hip_yaw": -0.19, "left_hip_pitch": 0.64,
    }  # fmt: skip
    for name, angle in crossed.items():
        low, high = m.joint(name).range
        assert low <= angle <= high, name
        d.qpos[m.joint(name).qposadr[0]] = angle
    mujoco.mj_forward(m, d)
    shanks = {m.geom("right_shank").id, m.geom("left_shank").id}
    assert any({c.geom1, c.geom2} == shanks for c in d.contact[: d.ncon])
    side = {g: m.geom(g).name.split("_")[0] for g in range(m.ngeom) if m.geom(g).name.startswith(("right", "left"))}
    waist = {m.geom("pelvis").id, m.geom("torso").id}
    for a in range(m.ngeom):
        for b in range(m.ngeom):
            collide = m.geom_contype[a] & m.geom_conaffinity[b] or m.geom_contype[b] & m.geom_conaffinity[a]
            if "foot" in m.geom(a).name + m.geom(b).name:  # feet collide with everything
                continue
            if (a in side and side.get(b) == side[a]) or (a in waist and b in side):
                assert not collide, (m.geom(a).name, m.geom(b).name)


def test_pd_hold_stands_for_ten_seconds():
    """A PD hold of the home posture keeps the robot healthy for 10 s (1000 steps)."""
    env = gym.make("bh-dyn-v0")
    obs, _ = env.reset(seed=0)
    hold = hold_policy(env)
    for step in range(1000):
        obs, _, terminated, truncated, info = env.step(hold(obs))
        assert not terminated, f"fell at step {step}"
    assert info["reward_survive"] == 4.0
    assert 0.95 < env.unwrapped.data.qpos[2] < 1.1
