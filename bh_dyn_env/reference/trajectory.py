"""The LIPM reference trajectory of a biped: task-space plan plus IK joint targets.

:func:`generate_reference` plans the gait (:mod:`.lipm`) and solves the whole-body IK
(:mod:`.ik`) at every sample of the launch, the transition steps and one period. The result,
a :class:`ReferenceTrajectory`, extends periodically to any length, so no episode can run
past it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import warnings
import zipfile
import zlib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np

from bh_dyn_env._checks import finite_array, is_finite_number, is_flag, is_integer
from bh_dyn_env.reference.ik import BipedSpec, FootFrame, IKError, WholeBodyIK, check_model_and_spec
from bh_dyn_env.reference.lipm import GaitParameters, as_gait, plan_gait

__all__ = ["ReferenceTrajectory", "generate_reference", "home_qpos", "model_fingerprint"]

# Bump when the generated numbers change for the same model and parameters.
FORMAT_VERSION = 3
CACHE_DIR = Path(__file__).parent / "cache"
REBUILD_COMMAND = "python -m bh_dyn_env.reference --rebuild-cache"
# The IK's residual at each sample, the norm of the CoM's and both foot frames' position errors together (m).
IK_TOLERANCE = 1e-6

_ARRAYS = ("com", "feet", "qpos", "stance", "stride")
_KINDS = {"b": "bools", "f": "floats"}  # integer postures could not take extended()'s stride


@dataclass(frozen=True, eq=False)
class ReferenceTrajectory:
    """Reference CoM, feet and posture every ``dt`` seconds, from rest in the home posture.

    Samples ``periodic_start`` to ``periodic_start + period - 1`` form one gait period (two
    steps); :meth:`extended` repeats it, shifted by ``stride`` each time. The arrays are
    read-only: one trajectory serves every environment of a process that asks for it. Two
    trajectories are equal when all their fields are, as after :meth:`save` and :meth:`load`.

    Attributes:
        dt: Sampling period (s).
        com: Whole-body CoM, shape ``(n, 3)``.
        feet: Right and left foot-frame positions, shape ``(n, 2, 3)``.
        qpos: Full model postures, root included, shape ``(n, nq)``.
        stance: Which feet bear weight, shape ``(n, 2)``.
        periodic_start: First sample of the repeating period.
        period: Samples per period.
        stride: World displacement per period, shape ``(3,)``.
        root_qpos: Index of the root position in ``qpos``.
        key: Fingerprint of the model, spec, parameters and ``dt`` it was generated for.
    """

    dt: float
    com: np.ndarray
    feet: np.ndarray
    qpos: np.ndarray
    stance: np.ndarray
    periodic_start: int
    period: int
    stride: np.ndarray
    root_qpos: int
    key: str

    def __post_init__(self) -> None:
        for name in _ARRAYS:
            view = np.asarray(getattr(self, name)).view()
            view.setflags(write=False)
            object.__setattr__(self, name, view)
        self._check()

    def _check(self) -> None:
        """A ValueError naming the first field that no trajectory has (as an edited archive may hold): the
        step would index or extend it wrongly, or take NaN for a target."""
        if not (is_finite_number(self.dt) and self.dt > 0):
            raise ValueError(f"ReferenceTrajectory.dt must be a positive number, got {self.dt!r}")
        for name, least in (("periodic_start", 0), ("period", 1), ("root_qpos", 0)):
            value = getattr(self, name)
            if not (is_integer(value) and value >= least):
                raise ValueError(f"ReferenceTrajectory.{name} must be an integer of at least {least}, got {value!r}")
        if not isinstance(self.key, str):
            raise ValueError(f"ReferenceTrajectory.key must be a str, got {self.key!r}")
        n = self.com.shape[0] if self.com.ndim else 0
        nq = self.qpos.shape[-1] if self.qpos.ndim == 2 else None
        layouts = {"com": ((n, 3), "(n, 3)"), "feet": ((n, 2, 3), "(n, 2, 3)"), "qpos": ((n, nq), "(n, nq)"),
                   "stance": ((n, 2), "(n, 2)"), "stride": ((3,), "(3,)")}  # fmt: skip
        for name, (shape, text) in layouts.items():
            array, kind = getattr(self, name), "b" if name == "stance" else "f"
            if n < 1 or array.shape != shape or array.dtype.kind != kind:
                raise ValueError(
                    f"ReferenceTrajectory.{name} must be an array of {_KINDS[kind]} of shape {text}, for the n >= 1 "
                    f"samples of com, got shape {array.shape} of {array.dtype}"
                )
            if kind == "f" and not np.isfinite(array).all():
                raise ValueError(f"ReferenceTrajectory.{name} must be finite")
        if self.root_qpos + 3 > nq:
            raise ValueError(f"ReferenceTrajectory.root_qpos={self.root_qpos} leaves no root position in {nq} qpos")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ReferenceTrajectory):
            return NotImplemented
        return all(np.array_equal(getattr(self, f.name), getattr(other, f.name)) for f in dataclasses.fields(self))

    def __hash__(self) -> int:
        return hash((self.key, len(self)))

    def __len__(self) -> int:
        return len(self.com)

    def extended(self, n: int) -> ReferenceTrajectory:
        """The first ``n`` samples, repeating the period as often as needed."""
        if not (is_integer(n) and n >= 1):
            raise ValueError(f"n must be a positive number of samples, got {n!r}")
        if n <= len(self):
            fields = {name: getattr(self, name)[:n] for name in ("com", "feet", "qpos", "stance")}
            return dataclasses.replace(self, **fields)
        if len(self) < self.periodic_start + self.period:  # cut from a longer one by this method
            raise ValueError(
                f"this trajectory of {len(self)} samples holds no whole period (samples {self.periodic_start} to "
                f"{self.periodic_start + self.period - 1}) to repeat; extend the trajectory it was cut from"
            )
        k = np.arange(n)
        wraps = np.maximum(k - self.periodic_start, 0) // self.period
        index = k - wraps * self.period
        shift = wraps[:, None] * self.stride
        qpos = self.qpos[index]
        qpos[:, self.root_qpos : self.root_qpos + 3] += shift
        return dataclasses.replace(
            self,
            com=self.com[index] + shift,
            feet=self.feet[index] + shift[:, None, :],
            qpos=qpos,
            stance=self.stance[index],
        )

    def phase(self, k: np.ndarray | int) -> np.ndarray:
        """Gait phase in [0, 2 pi) of sample(s) ``k``, zero at the start of each period.

        Raises:
            ValueError: If ``k`` is not integer sample indices (a float step or NaN has no sample).
        """
        index = np.asarray(k)
        if index.size and index.dtype.kind not in "iu":  # [] is a float array of no samples
            raise ValueError(f"k must be integer sample indices, got {k!r}")
        return 2 * np.pi * (((index - self.periodic_start) % self.period) / self.period)

    def save(self, path: str | Path) -> None:
        """Write the trajectory to ``path``, as it is named (an ``.npz`` archive; no suffix is added).

        The archive is written beside ``path`` and then renamed onto it, so an interrupted save
        never leaves a half-written file under the name, and a failed one leaves nothing.

        Raises:
            IsADirectoryError: If ``path`` is a folder.
            FileNotFoundError: If the folder ``path`` names does not exist (the error would name the
                partial file otherwise).
        """
        meta = {"dt": self.dt, "periodic_start": self.periodic_start, "period": self.period,
                "root_qpos": self.root_qpos, "key": self.key}  # fmt: skip
        path = Path(path)
        if path.is_dir():
            raise IsADirectoryError(f"cannot save the reference to {str(path)!r}: it is a folder, name a file")
        if not path.absolute().parent.is_dir():
            raise FileNotFoundError(f"cannot save the reference to {str(path)!r}: its folder does not exist")
        partial = path.with_name(f".{path.name}.partial")
        try:
            with open(partial, "wb") as file:  # given a file, NumPy does not append ".npz" to the name
                np.savez_compressed(file, meta=json.dumps(meta), **{name: getattr(self, name) for name in _ARRAYS})
            os.replace(partial, path)
        finally:
            partial.unlink(missing_ok=True)  # after a failure; after the rename there is none

    @classmethod
    def load(cls, path: str | Path) -> ReferenceTrajectory:
        """Read a trajectory written by :meth:`save`.

        Raises:
            ValueError: If ``path`` holds no such trajectory (another archive, or not one at all).
        """
        try:
            with np.load(path) as archive:
                meta = json.loads(str(archive["meta"]))
                return cls(**meta, **{name: archive[name] for name in _ARRAYS})
        # NumPy calls a non-archive "pickled data"; a truncated or corrupted archive raises
        # BadZipFile, EOFError, zlib.error or OSError.
        except (KeyError, TypeError, ValueError, EOFError, OSError, zipfile.BadZipFile, zlib.error) as error:
            raise ValueError(f"{path} is not a trajectory written by ReferenceTrajectory.save ({error})") from error


def home_qpos(model: mujoco.MjModel, spec: BipedSpec) -> np.ndarray:
    """The home posture: the spec's keyframe, or ``qpos0`` without one."""
    check_model_and_spec(model, spec)
    if spec.keyframe is None:
        return model.qpos0.copy()
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, spec.keyframe)
    if key < 0:
        raise ValueError(f"keyframe {spec.keyframe!r} is not in the model")
    return model.key_qpos[key].copy()


def model_fingerprint(model: mujoco.MjModel) -> str:
    """A hash of the model quantities the reference depends on."""
    digest = hashlib.sha256()
    for name in ("body_pos", "body_quat", "body_ipos", "body_iquat", "body_mass", "body_inertia",
                 "jnt_type", "jnt_axis", "jnt_pos", "jnt_range", "jnt_limited", "site_pos",
                 "site_quat", "site_bodyid", "qpos0", "key_qpos"):  # fmt: skip
        digest.update(np.ascontiguousarray(getattr(model, name)).tobytes())
    return digest.hexdigest()


def _named_elements(model: mujoco.MjModel, spec: BipedSpec) -> list:
    """The elements the spec's names pick out in ``model``, and where a foot geom sits on its body: models
    that differ only in which element bears a name (swapped sole sites) must not share a reference."""
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, spec.root_body)
    joints = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in spec.leg_joints]
    feet = []
    for frame in (FootFrame(model, name) for name in spec.feet):
        placement = []
        if frame.kind == mujoco.mjtObj.mjOBJ_GEOM:  # a site's placement is in the fingerprint
            placement = [int(model.geom_bodyid[frame.id]), *model.geom_pos[frame.id], *model.geom_quat[frame.id]]
        feet.append([int(frame.kind), frame.id, frame.height, *map(float, placement)])
    return [root, joints, feet]


def _key(
    model: mujoco.MjModel, spec: BipedSpec, gait: GaitParameters, dt: float, home: np.ndarray | None = None
) -> str:
    home = home_qpos(model, spec) if home is None else home
    fields = [
        FORMAT_VERSION,
        model_fingerprint(model),
        dataclasses.asdict(spec),
        dataclasses.asdict(gait),
        dt,
        _named_elements(model, spec),
    ]
    payload = json.dumps([*fields, home.tolist()], sort_keys=True)
    return hashlib.sha256(payload.encode()).hexdigest()[:32]


def generate_reference(
    model: mujoco.MjModel,
    spec: BipedSpec,
    gait: GaitParameters | dict | None = None,
    dt: float = 0.01,
    use_cache: bool = True,
    home: np.ndarray | None = None,
) -> ReferenceTrajectory:
    """Generate the reference gait of ``model`` from its home posture.

    Args:
        model: The biped's MuJoCo model (not modified).
        spec: Names of root body, feet and leg joints.
        gait: Gait parameters, or a dict of the fields that differ from the paper's; the
            paper's by default.
        dt: Sampling period (s), normally the environment's control period.
        use_cache: Reuse a trajectory generated earlier in this process, or one shipped in
            the package's cache folder, when its fingerprint matches. ``False`` solves afresh
            and leaves both as they were, so the environments made later in the process use
            the same reference as those of any other process.
        home: The posture the gait starts from, shape ``(nq,)``, standing on the floor; by
            default the spec's keyframe (``qpos0`` without one). Needed for models without a
            standing keyframe, such as Gymnasium's humanoid.

    Raises:
        ValueError: For bad gait parameters, names or home posture, or an :class:`IKError`
            when the IK cannot reach the planned targets within the joint limits.
    """
    check_model_and_spec(model, spec)
    gait = as_gait(gait, GaitParameters())
    if not is_flag(use_cache):
        raise ValueError(f"use_cache must be True or False, got {use_cache!r}")
    if not (is_finite_number(dt) and dt > 0):
        raise ValueError(f"dt must be a positive number, got {dt!r}")
    dt = float(dt)
    home = home_qpos(model, spec) if home is None else finite_array("home", home, (model.nq,))
    key = _key(model, spec, gait, dt, home)
    if not use_cache:
        return _solve(model, spec, gait, dt, key, home)
    cached = _cached(key)
    return cached if cached is not None else _remember(_solve(model, spec, gait, dt, key, home))


_memory: dict[str, ReferenceTrajectory] = {}


def _remember(reference: ReferenceTrajectory) -> ReferenceTrajectory:
    _memory[reference.key] = reference
    return reference


def _cached(key: str) -> ReferenceTrajectory | None:
    if key in _memory:
        return _memory[key]
    path = _shipped().get(key)
    if path is None:
        return None
    try:
        reference = ReferenceTrajectory.load(path)
        if reference.key != key:  # a file renamed, or copied in by hand
            raise ValueError(f"{path} holds the reference of key {reference.key}, not of its name")
    except ValueError as error:  # a damaged or misnamed file: the reference is solved, as without a cache
        warnings.warn(f"{error}; solving the reference instead. Rebuild the cache with {REBUILD_COMMAND}", stacklevel=2)
        return None
    return _remember(reference)


@lru_cache(maxsize=1)
def _shipped() -> dict[str, Path]:
    """Shipped cache files by key; the key is the file name."""
    return {path.stem: path for path in CACHE_DIR.glob("*.npz")}


def _solve(model, spec: BipedSpec, gait: GaitParameters, dt: float, key: str, home: np.ndarray) -> ReferenceTrajectory:
    ik = WholeBodyIK(model, spec)
    q = ik.checked_posture(home, "home")
    home_com, home_feet, home_quat = ik.frame_poses(q)
    # The gait is planned on the ground below the foot frames, and the frames stand their height above it.
    lift = np.array([[0.0, 0.0, frame.height] for frame in ik.feet])
    home_soles = home_feet - lift
    plan = plan_gait(gait, dt, home_com, home_soles, np.asarray(spec.forward, dtype=float))
    feet = plan.feet + lift
    n = len(plan.com)
    qpos = np.empty((n, model.nq))
    for k in range(n):
        q, residual = ik.solve(q, plan.com[k], feet[k], home_quat)
        if residual > IK_TOLERANCE:
            # Before the first step the feet stand where home puts them: the home may be to blame too.
            standing = np.array_equal(plan.feet[k], home_soles)
            home = "; or check the home posture: the feet still stand where it puts them" if standing else ""
            raise IKError(
                f"the IK cannot reach the planned CoM and feet at t={k * dt:.3f} s "
                f"(residual {residual:.2e}) within the joint limits; reduce step_length or step_width, "
                f"or change swing_height or com_height{home}"
            )
        qpos[k] = q
    return ReferenceTrajectory(
        dt=dt,
        com=plan.com,
        feet=feet,
        qpos=qpos,
        stance=plan.stance,
        periodic_start=plan.periodic_start,
        period=plan.period,
        stride=plan.stride,
        root_qpos=int(ik.root_qpos),
        key=key,
    )
