"""Whole-body inverse kinematics on a MuJoCo model: damped Gauss-Newton, positions first.

The unknowns are the root translation and the leg joints; every other joint, and the root
orientation, stay at their home values. The targets are, in order of priority, the positions
of the whole-body CoM and of each foot frame, then the orientation of each foot frame (its
home orientation). Each iteration takes the damped least-squares step (Levenberg-Marquardt
damping) of the position task and, within that task's null space, the damped least-squares
step of the orientation task. A 6-DOF leg reaches both, so the result is exact; a leg with
fewer joints (a 4-DOF humanoid leg) reaches the positions exactly and the orientations as
closely as the positions allow. The joint targets the reference produces are thus consistent
with the simulated robot by construction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from bh_dyn_env._checks import finite_array, is_finite_number, is_integer

__all__ = ["BipedSpec", "IKError", "WholeBodyIK"]

# Rows of the residual: CoM, right and left foot positions (the primary task), then the
# right and left foot orientations.
_POSITION_ROWS = 9
_ROWS = 15

MIN_DAMPING = 1e-12
"""The smallest damping accepted: some 4500 times the round-off (2.2e-16) of ``J^T J``'s unit-scale entries."""


@dataclass(frozen=True)
class BipedSpec:
    """The names the reference gait needs from a biped's MuJoCo model.

    Attributes:
        root_body: The body with the free joint; the CoM is that of its subtree.
        feet: Names of the right and left foot frames, looked up as sites (preferred, on the soles), colliding
            sphere geoms (spherical feet: the centre, kept its radius above the floor in stance), then
            bodies: a sphere geom and a body of one name give the sphere.
        leg_joints: Hinge joints the IK moves; all other joints keep their home values.
        forward: Walking direction, a horizontal world vector.
        keyframe: Name of the keyframe with the home posture; ``None`` uses ``qpos0``.
    """

    root_body: str
    feet: tuple[str, str]
    leg_joints: tuple[str, ...]
    forward: tuple[float, float, float] = (0.0, 1.0, 0.0)
    keyframe: str | None = "home"

    def __post_init__(self) -> None:
        """Refuse what MuJoCo's name look-ups and the gait planner cannot take, naming the field."""
        if not _is_name(self.root_body):
            raise ValueError(f"root_body must be a body name, got {self.root_body!r}")
        feet = _names(self.feet)
        if feet is None or len(feet) != 2:
            raise ValueError(f"feet must name two frames (right, left), got {self.feet!r}")
        leg_joints = _names(self.leg_joints)
        if not leg_joints:
            raise ValueError(f"leg_joints must name at least one joint, got {self.leg_joints!r}")
        forward = _horizontal_unit_vector(self.forward)
        if forward is None:
            raise ValueError(f"forward must be a horizontal unit vector (x, y, 0), got {self.forward!r}")
        if self.keyframe is not None and not _is_name(self.keyframe):
            raise ValueError(f"keyframe must be a keyframe name or None, got {self.keyframe!r}")
        # Plain tuples: the spec is hashed, compared and written into the reference cache's key.
        object.__setattr__(self, "feet", feet)
        object.__setattr__(self, "leg_joints", leg_joints)
        object.__setattr__(self, "forward", forward)


def _is_name(value: object) -> bool:
    return isinstance(value, str) and bool(value)


def _names(value: object) -> tuple[str, ...] | None:
    """``value`` as a tuple of names, or None if it is a single string or holds anything else."""
    if isinstance(value, str):
        return None
    try:
        names = tuple(value)
    except TypeError:
        return None
    return names if all(_is_name(name) for name in names) else None


def _horizontal_unit_vector(value: object) -> tuple[float, float, float] | None:
    """``value`` as three floats (x, y, 0) with x^2 + y^2 = 1, or None if it is not one."""
    if isinstance(value, str) or not hasattr(value, "__len__") or len(value) != 3:
        return None
    if not all(is_finite_number(v) for v in value):
        return None
    x, y, z = (float(v) for v in value)
    return (x, y, z) if z == 0.0 and math.isclose(math.hypot(x, y), 1.0, rel_tol=1e-9) else None


def _check_tuning(damping: float, tolerance: float, max_iterations: int, max_step: float) -> None:
    """Raise a ValueError naming the first IK setting that would make the solver wrong or idle."""
    # The orientation task's normal matrix is singular by construction (projected into the position
    # task's null space): only the damping makes it solvable, and a damping below round-off against
    # its unit-scale entries leaves it singular in floating point.
    if not (is_finite_number(damping) and damping >= MIN_DAMPING):
        raise ValueError(
            f"damping must be a number of at least {MIN_DAMPING:g} (a smaller one leaves the orientation task "
            f"singular), got {damping!r}"
        )
    for name, value in (("tolerance", tolerance), ("max_step", max_step)):
        if not (is_finite_number(value) and value > 0):
            raise ValueError(f"{name} must be a positive number, got {value!r}")
    if not (is_integer(max_iterations) and max_iterations >= 1):
        raise ValueError(f"max_iterations must be a positive integer, got {max_iterations!r}")


def _is_zero_quaternion(quat: np.ndarray) -> bool:
    """Whether MuJoCo takes ``quat`` for zero: it reads a norm below ``mjMINVAL`` as the identity, unreported."""
    return math.sqrt(quat.dot(quat)) < mujoco.mjMINVAL


def check_model_and_spec(model: object, spec: object) -> None:
    """A ValueError naming ``model`` or ``spec`` if it is not a ``mujoco.MjModel`` or a :class:`BipedSpec`:
    pybind's TypeError, or an AttributeError, would name neither the argument nor the type."""
    if not isinstance(model, mujoco.MjModel):
        raise ValueError(f"model must be a mujoco.MjModel, got {type(model).__name__}")
    if not isinstance(spec, BipedSpec):
        raise ValueError(f"spec must be a BipedSpec, got {type(spec).__name__}")


class IKError(ValueError):
    """Raised by :func:`~bh_dyn_env.reference.generate_reference` when the IK cannot reach a sample's targets
    within tolerance."""


class FootFrame:
    """A foot frame: the site of that name, else its colliding sphere geom (a spherical foot), else its body; with
    its pose, its Jacobian and ``height``, how high it stands above level ground its foot touches.

    A sphere's centre stands its radius high whatever the foot's tilt, where a point fixed on the
    sphere's surface sinks into the floor as the foot tilts; a site or body is taken to be on the sole
    (height 0).
    """

    def __init__(self, model: mujoco.MjModel, name: str):
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
        geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        # A sphere that touches nothing (a visual ball) is no foot: its body is the frame then.
        colliding = geom >= 0 and bool(model.geom_contype[geom] or model.geom_conaffinity[geom])
        sphere = colliding and model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_SPHERE
        self.height = 0.0
        if site >= 0:
            self.kind, self.id = mujoco.mjtObj.mjOBJ_SITE, site
        elif sphere:
            self.kind, self.id = mujoco.mjtObj.mjOBJ_GEOM, geom
            self.height = float(model.geom_size[geom, 0])
        elif body >= 0:
            self.kind, self.id = mujoco.mjtObj.mjOBJ_BODY, body
        elif geom >= 0:
            raise ValueError(
                f"foot frame {name!r} is a geom that is not a colliding sphere; name a site on its sole instead"
            )
        else:
            raise ValueError(f"foot frame {name!r} is neither a site, a colliding sphere geom nor a body of the model")

    def pose(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        if self.kind == mujoco.mjtObj.mjOBJ_SITE:
            return data.site_xpos[self.id], data.site_xmat[self.id]
        if self.kind == mujoco.mjtObj.mjOBJ_GEOM:
            return data.geom_xpos[self.id], data.geom_xmat[self.id]
        return data.xpos[self.id], data.xmat[self.id]

    def jacobian(self, model, data, jacp, jacr) -> None:
        if self.kind == mujoco.mjtObj.mjOBJ_SITE:
            mujoco.mj_jacSite(model, data, jacp, jacr, self.id)
        elif self.kind == mujoco.mjtObj.mjOBJ_GEOM:
            mujoco.mj_jacGeom(model, data, jacp, jacr, self.id)
        else:
            mujoco.mj_jacBody(model, data, jacp, jacr, self.id)


def _damped_step(jacobian: np.ndarray, residual: np.ndarray, damping: float) -> tuple[np.ndarray, np.ndarray]:
    """The damped least-squares step ``(J^T J + damping I)^-1 J^T r`` and a basis of J's row space.

    The basis is orthonormal, one row per singular value above round-off.
    """
    u, s, vt = np.linalg.svd(jacobian, full_matrices=False)
    step = vt.T @ (s / (s * s + damping) * (u.T @ residual))
    rank = int(np.count_nonzero(s > s[0] * 1e-12)) if s.size and s[0] > 0 else 0
    return step, vt[:rank]


class WholeBodyIK:
    """Solve for root translation and leg joints that put the CoM and feet on targets.

    Args:
        model: The MuJoCo model; a private ``MjData`` is used, the model is not changed.
        spec: Names of the root body, feet and leg joints.
        damping: Levenberg-Marquardt damping of both tasks (added to ``J^T J``), at least
            ``MIN_DAMPING`` (1e-12).
        tolerance: Convergence threshold on the largest step component (m or rad).
        max_iterations: Iteration cap per solve.
        max_step: Largest step component (m or rad) of one iteration; a longer step is
            shortened. From afar a full Gauss-Newton step can move a joint by radians and
            leave the leg pinned at its limits; the reference's warm-started samples take
            steps far below it.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        spec: BipedSpec,
        damping: float = 1e-6,
        tolerance: float = 1e-10,
        max_iterations: int = 100,
        max_step: float = 0.5,
    ):
        check_model_and_spec(model, spec)
        _check_tuning(damping, tolerance, max_iterations, max_step)
        self.model = model
        self.data = mujoco.MjData(model)
        self.spec = spec
        self.root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, spec.root_body)
        if self.root < 0:
            raise ValueError(f"root body {spec.root_body!r} is not in the model")
        root_joint = model.body_jntadr[self.root]
        if root_joint < 0 or model.jnt_type[root_joint] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError(f"root body {spec.root_body!r} has no free joint")
        self.feet = [FootFrame(model, name) for name in spec.feet]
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
        self.damping = damping
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        self.max_step = max_step
        n = len(self.columns)
        self._jac = np.zeros((_ROWS, n))
        self._residual = np.zeros(_ROWS)
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))
        self._quat = np.zeros(4)
        self._rotvec = np.zeros(3)

    def checked_posture(self, qpos: ArrayLike, name: str = "qpos") -> np.ndarray:
        """``qpos`` as a new float array of the model's ``nq`` finite entries with a non-zero root quaternion,
        or a ValueError naming ``name``."""
        q = finite_array(name, qpos, (self.model.nq,))
        quat = slice(self.root_qpos + 3, self.root_qpos + 7)
        if _is_zero_quaternion(q[quat]):
            raise ValueError(f"{name}'s root quaternion ({name}[{quat.start}:{quat.stop}]) must not be zero")
        return q

    def _kinematics(self, qpos: np.ndarray) -> None:
        d = self.data
        d.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)

    def frame_poses(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CoM, foot positions ``(2, 3)`` and foot orientations ``(2, 4)`` of a posture."""
        self._kinematics(self.checked_posture(qpos))
        positions = np.empty((2, 3))
        quats = np.empty((2, 4))
        for i, frame in enumerate(self.feet):
            pos, mat = frame.pose(self.data)
            positions[i] = pos
            mujoco.mju_mat2Quat(quats[i], mat)
        return self.data.subtree_com[self.root].copy(), positions, quats

    def _linearize(self, com: np.ndarray, feet: np.ndarray, feet_quat: np.ndarray) -> None:
        """Fill the residual and Jacobian at the posture in ``self.data``, positions first."""
        m, d, r, J = self.model, self.data, self._residual, self._jac
        cols = self.columns
        r[0:3] = com - d.subtree_com[self.root]
        mujoco.mj_jacSubtreeCom(m, d, self._jacp, self.root)
        J[0:3] = self._jacp[:, cols]
        for i, frame in enumerate(self.feet):
            pos, mat = frame.pose(d)
            row, rot_row = 3 + 3 * i, _POSITION_ROWS + 3 * i
            r[row : row + 3] = feet[i] - pos
            mujoco.mju_mat2Quat(self._quat, mat)
            # Orientation error as a world-frame rotation vector taking the foot to its target.
            mujoco.mju_subQuat(self._rotvec, feet_quat[i], self._quat)
            r[rot_row : rot_row + 3] = mat.reshape(3, 3) @ self._rotvec
            frame.jacobian(m, d, self._jacp, self._jacr)
            J[row : row + 3] = self._jacp[:, cols]
            J[rot_row : rot_row + 3] = self._jacr[:, cols]

    def _step(self) -> np.ndarray:
        """The position task's step plus the orientation task's step within its null space."""
        J, r, p = self._jac, self._residual, _POSITION_ROWS
        primary, row_space = _damped_step(J[:p], r[:p], self.damping)
        # Orientation Jacobian restricted to motions that leave the positions unchanged: its
        # damped step lies in that null space too. Normal equations, as it is rank-deficient
        # where the legs cannot reach the orientations.
        orientation = J[p:] - (J[p:] @ row_space.T) @ row_space
        normal = orientation.T @ orientation
        normal.flat[:: normal.shape[0] + 1] += self.damping
        secondary = np.linalg.solve(normal, orientation.T @ (r[p:] - J[p:] @ primary))
        # Project out the round-off that the near-singular solve amplifies along the row space.
        secondary -= row_space.T @ (row_space @ secondary)
        return primary + secondary

    def solve(
        self, qpos: np.ndarray, com: np.ndarray, feet: np.ndarray, feet_quat: np.ndarray
    ) -> tuple[np.ndarray, float]:
        """Solve from the initial posture ``qpos``.

        Iterates until a step falls below ``tolerance`` (the orientation residual need not
        vanish) or ``max_iterations`` is reached.

        Args:
            qpos: Initial posture, ``(nq,)``.
            com: Target of the whole-body CoM, ``(3,)``.
            feet: Targets of the foot frames (right, left), ``(2, 3)``.
            feet_quat: Target orientations of the foot frames as quaternions ``(2, 4)`` of any
                non-zero norm (MuJoCo's quaternion difference does not depend on it).

        Returns:
            The posture and the norm of its position residual (CoM and both feet, m).

        Raises:
            ValueError: Naming the argument, if one is not finite, has another shape, or a
                quaternion (a target's, or the root's in ``qpos``) is zero.
        """
        q = self.checked_posture(qpos)
        com = finite_array("com", com, (3,))
        feet = finite_array("feet", feet, (2, 3))
        feet_quat = finite_array("feet_quat", feet_quat, (2, 4))
        if any(_is_zero_quaternion(quat) for quat in feet_quat):  # it would count every orientation as reached
            raise ValueError(f"feet_quat must hold non-zero quaternions, got {feet_quat.tolist()}")
        for _ in range(self.max_iterations):
            self._kinematics(q)
            self._linearize(com, feet, feet_quat)
            step = self._step()
            joints = q[self.joint_qpos]
            blocked = ((joints <= self.lower) & (step[3:] < 0)) | ((joints >= self.upper) & (step[3:] > 0))
            if blocked.any():
                # Hold the joints that would leave their range; the others take over their share.
                self._jac[:, 3 + np.flatnonzero(blocked)] = 0.0
                step = self._step()
            largest = np.abs(step).max()
            if largest > self.max_step:  # a far target: move towards it, not onto the joint limits
                step *= self.max_step / largest
            q[self.root_qpos : self.root_qpos + 3] += step[:3]
            q[self.joint_qpos] = np.clip(q[self.joint_qpos] + step[3:], self.lower, self.upper)
            if largest < self.tolerance:
                break
        return q, self._position_error(q, com, feet)

    def _position_error(self, qpos: np.ndarray, com: np.ndarray, feet: np.ndarray) -> float:
        """Norm of the CoM and foot position residual of a posture (m)."""
        self._kinematics(qpos)
        d = self.data
        error = [com - d.subtree_com[self.root]]
        error.extend(feet[i] - frame.pose(d)[0] for i, frame in enumerate(self.feet))
        return float(np.linalg.norm(np.concatenate(error)))
