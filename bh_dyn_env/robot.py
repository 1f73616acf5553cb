"""Names and files of the BH biped model; code looks ids up from these, never by index."""

from __future__ import annotations

from pathlib import Path

from bh_dyn_env.reference.ik import BipedSpec

XML_DIR = Path(__file__).parent / "xml"
SCENE_XML = XML_DIR / "scene.xml"

ROOT_BODY = "waist"
FEET_SITES = ("right_sole", "left_sole")
HOME_KEYFRAME = "home"
FORWARD = (0.0, 1.0, 0.0)  # the robot walks along +y

# Table II's joint order within a leg; the right leg comes first.
LEG_JOINTS = ("hip_roll", "hip_yaw", "hip_pitch", "knee", "knee_passive", "ankle_roll", "ankle_pitch")
ACTUATED_JOINTS = tuple(f"{side}_{joint}" for side in ("right", "left") for joint in LEG_JOINTS)
# The passive knees are elastic: the reference keeps them at their spring rest angle.
IK_JOINTS = tuple(name for name in ACTUATED_JOINTS if not name.endswith("knee_passive"))

BIPED_SPEC = BipedSpec(
    root_body=ROOT_BODY, feet=FEET_SITES, leg_joints=IK_JOINTS, forward=FORWARD, keyframe=HOME_KEYFRAME
)
