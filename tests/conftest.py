"""Shared fixtures and helpers for the test suite."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np
import pytest

import bh_dyn_env  # noqa: F401  (registers the environments)
from bh_dyn_env import robot


def pd_hold_action(env: gym.Env, kp: float = 500.0, kd: float = 5.0) -> np.ndarray:
    """Normalised torques of a joint-space PD controller holding the home posture."""
    base = env.unwrapped
    model, data = base.model, base.data
    joints = [model.joint(name) for name in robot.ACTUATED_JOINTS]
    q = np.array([data.qpos[j.qposadr[0]] for j in joints])
    qd = np.array([data.qvel[j.dofadr[0]] for j in joints])
    q_home = np.array([base.init_qpos[j.qposadr[0]] for j in joints])
    gear = np.array([model.actuator(name).gear[0] for name in robot.ACTUATED_JOINTS])
    torque = kp * (q_home - q) - kd * qd
    return np.clip(torque / gear, -1.0, 1.0).astype(np.float32)


@pytest.fixture(scope="session")
def bh_model():
    """The BH biped's MuJoCo model, loaded once."""
    import mujoco

    return mujoco.MjModel.from_xml_path(str(robot.SCENE_XML))
