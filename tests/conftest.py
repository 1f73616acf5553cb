"""Shared fixtures and helpers for the test suite."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest
from hypothesis import settings

import bh_dyn_env  # noqa: F401  (registers the environments)
from bh_dyn_env import robot

# The property tests draw the same examples on every run, so that a CI failure reproduces;
# HYPOTHESIS_PROFILE=explore draws new ones.
settings.register_profile("reproducible", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "reproducible"))


@pytest.fixture(scope="session")
def bh_model():
    """The BH biped's MuJoCo model, loaded once."""
    import mujoco

    return mujoco.MjModel.from_xml_path(str(robot.SCENE_XML))
