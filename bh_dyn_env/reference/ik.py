"""Whole-body inverse kinematics on a MuJoCo model (damped Gauss-Newton, Levenberg-Marquardt).

The unknowns are the root translation and the leg joints; every other joint, and the root
orientation, stay at their home values. The targets are the whole-body CoM and the pose of
each foot frame (its position, and its home orientation), so the joint targets the reference
produces are consistent with the simulated robot by construction.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

__all__ = ["BipedSpec", "IKError", "WholeBodyIK"]


@dataclass(frozen=True)
class BipedSpec:
    """The names the reference gait needs from a biped's MuJoCo model.

    Attributes:
        root_body: The body with the free joint; the CoM is that of its subtree.
        feet: Names of the right and left foot frames: sites (preferred, on the soles) or bodies.
        leg_joints: Hinge joints the IK moves; all other joints keep their home values.
        forward: Walking direction, a horizontal world vector.
        keyframe: Name of the keyframe with the home posture; ``None`` uses ``qpos0``.
    """

    root_body: str
    feet: tuple[str, str]
    leg_joints: tuple[str, ...]
    forward: tuple[float, float, float] = (0.0, 1.0, 0.0)
    keyframe: str | None = "home"


class IKError(ValueError):
    """Raised when the IK cannot reach a target within tolerance."""


class _Frame:
    """A foot frame: a site or a body, with its Jacobian function."""

    def __init__(self, model: mujoco.MjModel, name: str):
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        if site >= 0:
            self.id, self.is_site = site, True
        elif body >= 0:
            self.id, self.is_site = body, False
        else:
            raise ValueError(f"foot frame {name!r} is neither a site nor a body of the model")

    def pose(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        if self.is_site:
            return data.site_xpos[self.id], data.site_xmat[self.id]
        return data.xpos[self.id], data.xmat[self.id]

    def jacobian(self, model, data, jacp, jacr) -> None:
        if self.is_site:
            mujoco.mj_jacSite(model, data, jacp, jacr, self.id)
        else:
            mujoco.mj_jacBody(model, data, jacp, jacr, self.id)


class WholeBodyIK:
    """Solve for root translation and leg joints that put the CoM and feet on targets.

    Args:
        model: The MuJoCo model; a private ``MjData`` is used, the model is not changed.
        spec: Names of the root body, feet and leg joints.
        rotation_weight: Weight of foot orientation errors (rad) against position errors (m).
        tolerance: Convergence threshold on the weighted residual norm.
        max_iterations: Iteration cap per solve.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        spec: BipedSpec,
        rotation_weight: float = 0.3,
        tolerance: float = 1e-10,
        max_iterations: int = 100,
    ):
        self.model = model
        self.data = mujoco.MjData(model)
        self.spec = spec
        self.root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, spec.root_body)
        if self.root < 0:
            raise ValueError(f"root body {spec.root_body!r} is not in the model")
        root_joint = model.body_jntadr[self.root]
        if root_joint < 0 or model.jnt_type[root_joint] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError(f"root body {spec.root_body!r} has no free joint")
        self.feet = [_Frame(model, name) for name in spec.feet]
        joints = []
        for name in spec.leg_joints:
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if j < 0:
                raise ValueError(f"leg joint {name!r} is not in the model")
            if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
                raise ValueError(f"leg joint {name!r} is not a hinge")
            joints.append(j)
        joints = np.array(joints)
        self.root_qpos = model.jnt_qposadr[root_joint]
        self.joint_qpos = model.jnt_qposadr[joints]
        root_dof = model.jnt_dofadr[root_joint]
        self.columns = np.r_[root_dof : root_dof + 3, model.jnt_dofadr[joints]]
        limited = model.jnt_limited[joints].astype(bool)
        self.lower = np.where(limited, model.jnt_range[joints, 0], -np.inf)
        self.upper = np.where(limited, model.jnt_range[joints, 1], np.inf)
        self.rotation_weight = rotation_weight
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        n = len(self.columns)
        self._jac = np.zeros((15, n))
        self._residual = np.zeros(15)
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))
        self._quat = np.zeros(4)
        self._rotvec = np.zeros(3)

    def frame_poses(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CoM, foot positions ``(2, 3)`` and foot orientations ``(2, 4)`` of a posture."""
        d = self.data
        d.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)
        positions = np.empty((2, 3))
        quats = np.empty((2, 4))
        for i, frame in enumerate(self.feet):
            pos, mat = frame.pose(d)
            positions[i] = pos
            mujoco.mju_mat2Quat(quats[i], mat)
        return d.subtree_com[self.root].copy(), positions, quats

    def _linearize(self, com: np.ndarray, feet: np.ndarray, feet_quat: np.ndarray) -> None:
        """Fill the weighted residual and Jacobian at the posture in ``self.data``."""
        m, d, r, J = self.model, self.data, self._residual, self._jac
        cols, w = self.columns, self.rotation_weight
        r[0:3] = com - d.subtree_com[self.root]
        mujoco.mj_jacSubtreeCom(m, d, self._jacp, self.root)
        J[0:3] = self._jacp[:, cols]
        for i, frame in enumerate(self.feet):
            pos, mat = frame.pose(d)
            row = 3 + 6 * i
            r[row : row + 3] = feet[i] - pos
            mujoco.mju_mat2Quat(self._quat, mat)
            # Orientation error as a world-frame rotation vector taking the foot to its target.
            mujoco.mju_subQuat(self._rotvec, feet_quat[i], self._quat)
            r[row + 3 : row + 6] = w * (mat.reshape(3, 3) @ self._rotvec)
            frame.jacobian(m, d, self._jacp, self._jacr)
            J[row : row + 3] = self._jacp[:, cols]
            J[row + 3 : row + 6] = w * self._jacr[:, cols]

    def solve(
        self, qpos: np.ndarray, com: np.ndarray, feet: np.ndarray, feet_quat: np.ndarray
    ) -> tuple[np.ndarray, float]:
        """Solve from the initial posture ``qpos``; returns the posture and the residual norm."""
        m, d = self.model, self.data
        q = np.array(qpos, dtype=float)
        damping = 1e-6
        cost = np.inf
        previous = q
        for _ in range(self.max_iterations):
            d.qpos[:] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            self._linearize(com, feet, feet_quat)
            new_cost = float(self._residual @ self._residual)
            if new_cost > cost:
                # The last step overshot: undo it and damp harder (Levenberg-Marquardt).
                q = previous
                damping *= 10
                continue
            cost = new_cost
            if cost < self.tolerance**2:
                break
            JT = self._jac.T
            step = np.linalg.solve(JT @ self._jac + damping * np.eye(JT.shape[0]), JT @ self._residual)
            damping = max(damping / 10, 1e-9)
            previous = q.copy()
            q[self.root_qpos : self.root_qpos + 3] += step[:3]
            q[self.joint_qpos] = np.clip(q[self.joint_qpos] + step[3:], self.lower, self.upper)
        return q, float(np.sqrt(cost))
