"""Tracking a reference on a simulation: the targets and errors of each step, and a whole reference replayed."""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from bh_dyn_env.reference.ik import BipedSpec, FootFrame, WholeBodyIK, check_model_and_spec
from bh_dyn_env.reference.lipm import GaitParameters
from bh_dyn_env.reference.trajectory import ReferenceTrajectory, generate_reference

__all__ = ["ReferenceTracker", "checked_joints", "name_id", "name_ids", "replay_errors"]


def name_ids(model: mujoco.MjModel, kind: mujoco.mjtObj, names: tuple[str, ...]) -> np.ndarray:
    """Ids of named model elements, with an error naming any that is missing."""
    ids = np.array([mujoco.mj_name2id(model, kind, name) for name in names], dtype=int)
    missing = [name for name, i in zip(names, ids, strict=True) if i < 0]
    if missing:
        raise ValueError(f"the model has no {kind.name.removeprefix('mjOBJ_').lower()} named {', '.join(missing)}")
    return ids


def name_id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    """The id of one named model element, with an error naming it if it is missing."""
    return int(name_ids(model, kind, (name,))[0])


def checked_joints(model: mujoco.MjModel, joints: object) -> tuple[str, ...]:
    """``joints`` as a tuple of distinct names of the model's hinge and slide joints, or a ValueError naming
    what is wrong: a free or ball joint has no single angle to track, and a joint named twice counts twice."""
    names = isinstance(joints, Sequence) and not isinstance(joints, str) and all(isinstance(n, str) for n in joints)
    if not (names and joints):
        raise ValueError(f"joints must be a non-empty sequence of joint names, got {joints!r}")
    if len(set(joints)) != len(joints):
        raise ValueError(f"joints must be distinct, got {joints!r}")
    scalar = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    for name, joint in zip(joints, name_ids(model, mujoco.mjtObj.mjOBJ_JOINT, tuple(joints)), strict=True):
        if int(model.jnt_type[joint]) not in scalar:
            kind = mujoco.mjtJoint(model.jnt_type[joint]).name.removeprefix("mjJNT_").lower()
            raise ValueError(f"joints: {name!r} is a {kind} joint; only hinge and slide joints have one angle to track")
    return tuple(joints)


def _runs(index: np.ndarray) -> list[slice]:
    """``index`` as slices over its runs of consecutive values, in order: indexing by a slice gives a view."""
    breaks = np.flatnonzero(np.diff(index) != 1) + 1
    return [slice(int(run[0]), int(run[-1]) + 1) for run in np.split(index, breaks)]


def replay_errors(model: mujoco.MjModel, spec: BipedSpec, reference: ReferenceTrajectory) -> tuple[float, float]:
    """How closely a reference's joint targets meet its planned feet and CoM on ``model``.

    Poses the model kinematically (base and joints) at every sample's ``qpos`` and returns the
    largest distance (m) of a foot frame from its target and of the whole-body CoM from its target.
    """
    ik = WholeBodyIK(model, spec)
    if not isinstance(reference, ReferenceTrajectory):
        raise ValueError(f"reference must be a ReferenceTrajectory, got {type(reference).__name__}")
    if reference.qpos.shape[1] != model.nq:
        raise ValueError(f"reference holds postures of {reference.qpos.shape[1]} qpos, the model has {model.nq}")
    worst_foot = worst_com = 0.0
    for qpos, feet_target, com_target in zip(reference.qpos, reference.feet, reference.com, strict=True):
        com, feet, _ = ik.frame_poses(qpos)
        worst_foot = max(worst_foot, float(np.linalg.norm(feet - feet_target, axis=1).max()))
        worst_com = max(worst_com, float(np.linalg.norm(com - com_target)))
    return worst_foot, worst_com


class ReferenceTracker:
    """The LIPM reference of a model, indexed by control step, and the errors against it.

    Measurements and targets share one layout: the whole-body CoM (3), the two foot frames
    (2 x 3) and the tracked joint angles.

    Args:
        model: The biped's model; the reference is generated on it.
        data: The simulation whose state is measured.
        spec: Root body, foot frames (sites, colliding sphere geoms or bodies) and IK joints of the biped.
        joints: Distinct hinge or slide joints whose angles are tracked (the actuated ones).
        gait: Gait parameters of the reference.
        dt: Control period (s); sample ``k`` is the target at ``k * dt`` after reset.
        home: Posture the reference starts from; by default the spec's keyframe (see
            :func:`~bh_dyn_env.reference.generate_reference`).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        spec: BipedSpec,
        joints: tuple[str, ...],
        gait: GaitParameters,
        dt: float,
        home: np.ndarray | None = None,
    ):
        check_model_and_spec(model, spec)
        joints = checked_joints(model, joints)  # before the IK, which takes longer
        self.joint_qpos = model.jnt_qposadr[name_ids(model, mujoco.mjtObj.mjOBJ_JOINT, joints)]
        self.reference: ReferenceTrajectory = generate_reference(model, spec, gait, dt, home=home)
        self._model_sizes = (model.nq, model.nbody, model.nsite, model.ngeom)
        self._root = name_id(model, mujoco.mjtObj.mjOBJ_BODY, spec.root_body)
        self._feet = [FootFrame(model, name) for name in spec.feet]  # the IK's frames, so its targets apply
        self.bind(data)
        n_joints = len(joints)
        # Sums squared errors into (CoM, feet, joints) in one product.
        self._groups = np.zeros((9 + n_joints, 3))
        self._groups[0:3, 0] = self._groups[3:9, 1] = self._groups[9:, 2] = 1.0
        self._extend(len(self.reference))

    def _extend(self, n: int) -> None:
        """Hold the first ``n`` samples as flat tables, for cheap indexing in the step."""
        table = self.reference.extended(n)
        self.phase = self.reference.phase(np.arange(n))
        self._rows = np.hstack([table.com, table.feet.reshape(n, -1), table.qpos[:, self.joint_qpos]])
        self.length = n

    def bind(self, data: mujoco.MjData) -> None:
        """Measure ``data`` from now on: a copy of the simulation (as unpickling makes) needs its own views.

        Raises:
            ValueError: If ``data`` is not an ``MjData`` of the tracker's model (by its sizes).
        """
        if not isinstance(data, mujoco.MjData):
            raise ValueError(f"data must be a mujoco.MjData, got {type(data).__name__}")
        if (data.qpos.size, len(data.xpos), len(data.site_xpos), len(data.geom_xpos)) != self._model_sizes:
            raise ValueError("data is not of the tracker's model: its qpos, bodies, sites or geoms differ in number")
        # Live views (MjData's buffers never move) whose concatenation is a measurement.
        self._views = (
            data.subtree_com[self._root],
            *(frame.pose(data)[0] for frame in self._feet),
            *(data.qpos[run] for run in _runs(self.joint_qpos)),
        )

    def ensure(self, k: int) -> None:
        """Make sample ``k`` available, extending the tables periodically when needed."""
        if k >= self.length:
            self._extend(max(2 * self.length, k + 1))

    def measure(self) -> np.ndarray:
        """The CoM, foot frames and joint angles, as a new vector laid out like the targets.

        After ``mj_step`` these are MuJoCo's: the CoM and frames from the kinematics of the last
        substep's start (one timestep behind ``qpos``), as Gymnasium's MuJoCo envs read them.
        """
        return np.concatenate(self._views)

    def errors(self, measured: np.ndarray, k: int) -> np.ndarray:
        """Squared distances ``[CoM, feet, joints]`` of a measurement from sample ``k``."""
        error = measured - self._rows[k]
        error *= error
        return error.dot(self._groups)

    def targets(self, k: int) -> dict[str, np.ndarray]:
        """The targets of sample ``k`` for ``info``, in an array of their own.

        Not views of the tables, which would be cheaper: Gymnasium's env checker requires that no
        two calls return data that share an object, since users keep what they are given.
        """
        row = self._rows[k].copy()
        return {"reference_com": row[0:3], "reference_feet": row[3:9].reshape(2, 3), "reference_joints": row[9:]}
