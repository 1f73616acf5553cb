"""The LIPM reference gait: planning (:mod:`.lipm`), IK on the model (:mod:`.ik`), trajectories."""

from bh_dyn_env.reference.ik import BipedSpec, IKError, WholeBodyIK
from bh_dyn_env.reference.lipm import GaitParameters, GaitPlan, plan_gait
from bh_dyn_env.reference.tracking import replay_errors
from bh_dyn_env.reference.trajectory import ReferenceTrajectory, generate_reference, home_qpos

__all__ = [
    "BipedSpec",
    "GaitParameters",
    "GaitPlan",
    "IKError",
    "ReferenceTrajectory",
    "WholeBodyIK",
    "generate_reference",
    "home_qpos",
    "plan_gait",
    "replay_errors",
]
