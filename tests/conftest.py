"""Shared fixtures and helpers for the test suite."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest

import bh_dyn_env  # noqa: F401  (registers the environments)
from bh_dyn_env import robot


@pytest.fixture(scope="session")
def bh_model():
    """The BH biped's MuJoCo model, loaded once."""
    import mujoco

    return mujoco.MjModel.from_xml_path(str(robot.SCENE_XML))
