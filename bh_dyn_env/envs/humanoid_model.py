"""Gymnasium's humanoid as a LIPM biped: names, home posture and gait.

Gymnasium's ``humanoid.xml`` has no standing keyframe (it starts 0.1 m above the floor with
straight legs, which the knee limits exclude). :func:`build_model` loads that XML unchanged
from Gymnasium's assets and adds, through ``mujoco.MjSpec``, a ``home`` keyframe standing on
the floor. The reference's foot frames are the foot spheres' centres, which stay a radius
above the floor in stance however the 4-joint legs tilt the feet. Code looks ids up by these
names, never by index.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import gymnasium
import mujoco
import numpy as np

from bh_dyn_env._checks import resolve_xml
from bh_dyn_env.reference import BipedSpec, GaitParameters
from bh_dyn_env.reference.tracking import name_id

ASSETS_DIR = Path(gymnasium.__file__).parent / "envs" / "mujoco" / "assets"
XML_FILE = "humanoid.xml"

ROOT_BODY = "torso"
FOOT_BODIES = ("right_foot", "left_foot")
FOOT_SPHERES = ("right_foot", "left_foot")  # the sphere geoms, named as their bodies in humanoid.xml
HOME_KEYFRAME = "home"
FORWARD = (1.0, 0.0, 0.0)  # the humanoid faces +x
LEG_JOINTS = tuple(f"{side}_{joint}" for side in ("right", "left") for joint in ("hip_x", "hip_z", "hip_y", "knee"))
# Home: hips flexed and knees bent (rad) so that the CoM stands above the soles (2.5 mm
# behind them), within the knee range (-160, -2) deg that excludes Gymnasium's straight-legged
# qpos0; from straight legs the CoM could not move without lengthening them.
HOME_JOINTS = {"right_hip_y": -0.2, "right_knee": -0.3, "left_hip_y": -0.2, "left_knee": -0.3}

BIPED_SPEC = BipedSpec(
    root_body=ROOT_BODY, feet=FOOT_SPHERES, leg_joints=LEG_JOINTS, forward=FORWARD, keyframe=HOME_KEYFRAME
)
# The same on Gymnasium's own model, which has no home keyframe: home_posture() gives the home.
GYMNASIUM_SPEC = dataclasses.replace(BIPED_SPEC, keyframe=None)
# The gait the 4-DOF legs reach within their joint limits, sampled at the env's dt = 0.015 s
# (every duration a whole number of samples): 0.6 s steps of 0.3 m, 0.5 m/s. The CoM walks
# 5 cm below its home height. The hips' 5 deg adduction limit bounds the lateral sway: this
# gait keeps 1.3 deg from it, longer supports or other step widths soon leave the legs' reach.
GAIT = GaitParameters(
    step_length=0.3,
    step_width=0.18,
    single_support=0.45,
    double_support=0.15,
    com_height=0.78,
    swing_height=0.08,
    launch_duration=0.9,
)


def build_model(xml_file: str | Path = XML_FILE) -> mujoco.MjModel:
    """Gymnasium's humanoid model with a standing ``home`` keyframe.

    Raises:
        ValueError: If the file is not a MuJoCo model with the humanoid's feet and leg joints, or a foot's
            sphere is not named as ``FOOT_SPHERES`` names it (the reference would track the foot body instead).
    """
    path = resolve_xml(xml_file, ASSETS_DIR)  # a bare name is one of Gymnasium's assets, as for Humanoid-v5
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        model = spec.compile()
    except ValueError as error:
        raise ValueError(f"xml_file {str(path)!r} is not a valid MuJoCo model: {error}") from error
    home = home_posture(model)
    for body_name, sphere_name in zip(FOOT_BODIES, FOOT_SPHERES, strict=True):
        sphere = model.geom(_foot_sphere(model, name_id(model, mujoco.mjtObj.mjOBJ_BODY, body_name))).name
        if sphere != sphere_name:
            raise ValueError(f"the sphere of foot body {body_name!r} must be named {sphere_name!r}, is {sphere!r}")
    spec.add_key(name=HOME_KEYFRAME, qpos=home)
    return spec.compile()


def home_posture(model: mujoco.MjModel) -> np.ndarray:
    """The standing home posture on a humanoid model: ``HOME_JOINTS``, foot spheres on the floor.

    Also the ``home`` argument that starts a reference on Gymnasium's own ``Humanoid-v5``
    model, whose keyframes are its straight-legged ``qpos0`` 0.1 m above the floor.
    """
    home = model.qpos0.copy()
    for name, angle in HOME_JOINTS.items():
        home[model.jnt_qposadr[name_id(model, mujoco.mjtObj.mjOBJ_JOINT, name)]] = angle
    data = mujoco.MjData(model)
    data.qpos[:] = home
    mujoco.mj_kinematics(model, data)
    spheres = [_foot_sphere(model, name_id(model, mujoco.mjtObj.mjOBJ_BODY, name)) for name in FOOT_BODIES]
    home[2] -= min(data.geom_xpos[sphere, 2] - model.geom_size[sphere, 0] for sphere in spheres)
    return home


def _foot_sphere(model: mujoco.MjModel, body: int) -> int:
    """The one sphere geom of a foot body."""
    geoms = range(model.body_geomadr[body], model.body_geomadr[body] + model.body_geomnum[body])
    spheres = [g for g in geoms if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
    if len(spheres) != 1:
        raise ValueError(f"foot body {model.body(body).name!r} must have exactly one sphere geom, has {len(spheres)}")
    return spheres[0]
