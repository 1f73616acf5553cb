"""Wrappers for any Gymnasium (or MO-Gymnasium) environment: actuator noise and the LIPM prior."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Sequence

import gymnasium as gym
import numpy as np
from gymnasium.spaces import Box
from numpy.typing import ArrayLike

from bh_dyn_env._checks import checked_action, is_finite_number, mujoco_base, nonnegative_array, unknown_fields
from bh_dyn_env.reference import BipedSpec, GaitParameters
from bh_dyn_env.reference.lipm import as_gait
from bh_dyn_env.reference.tracking import ReferenceTracker

__all__ = ["ActionNoise", "LIPMTrackingReward"]

# The noise generator draws from this child of the reset seed's SeedSequence, a stream apart
# from the environment's own np_random (seeded by the same seed).
_NOISE_STREAM = 0x4E4F495345  # "NOISE"


def recorded(value: object) -> object:
    """A constructor argument as the env spec records it: arrays as lists and NumPy scalars as Python numbers,
    within tuples and lists too, so ``spec.to_json()`` works."""
    if isinstance(value, np.ndarray | np.generic):
        return value.tolist()
    if isinstance(value, tuple | list):
        items = [recorded(item) for item in value]
        return items if isinstance(value, list) else tuple(items)
    return value


def wrapper_chain(env: gym.Env) -> Iterator[gym.Wrapper]:
    """``env`` and the wrappers it wraps, outermost first, down to (not including) the unwrapped env."""
    inner = env
    while isinstance(inner, gym.Wrapper):
        yield inner
        inner = inner.env


def copies_beneath(wrapper_type: type, env: gym.Env) -> int:
    """How many wrappers of ``wrapper_type`` ``env`` already is or wraps."""
    return sum(type(wrapper) is wrapper_type for wrapper in wrapper_chain(env))


def refuse_stacking(wrapper_type: type, env: gym.Env) -> None:
    """A ValueError if ``env`` is or wraps a ``wrapper_type`` already, for wrappers that two copies of would
    silently get wrong."""
    if copies_beneath(wrapper_type, env):
        raise ValueError(f"env is already wrapped in {wrapper_type.__name__}: use one, with the combined setting")


def stream_key(wrapper: gym.Wrapper, env: gym.Env, tag: int) -> tuple[int, ...]:
    """The ``SeedSequence`` spawn key of a wrapper's private stream: its tag, and, when it wraps
    others of its class, how many, so that stacked copies draw independent numbers."""
    depth = copies_beneath(type(wrapper), env)
    return (tag,) if depth == 0 else (tag, depth)


class ActionNoise(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Adds Gaussian actuator noise to every action before the environment applies it.

    Each action dimension ``i`` receives noise of standard deviation
    ``sigma * (high[i] - low[i]) / 2``, a fraction of its half-range, and the noisy action is
    clipped to the action space, so the environment only ever sees actions within its bounds (a
    NaN or infinite action is refused, as the package's envs refuse it), in the space's dtype
    unless they are floats wider than its own: a float64 action (a list of Python floats too)
    stays float64, as Gymnasium's ``ClipAction`` keeps it. The noise
    comes from a generator of the wrapper's own, seeded by ``reset(seed=...)`` and continued
    over later resets without a seed, as Gymnasium's ``np_random`` is: seeded runs reproduce,
    and the environment's own random numbers are those it draws without the wrapper. Rewards
    pass through unchanged, so the wrapper serves scalar and multi-objective environments
    alike (``reward_space`` stays on the unwrapped environment).

    Example:
        >>> import gymnasium as gym
        >>> import numpy as np
        >>> from bh_dyn_env.wrappers import ActionNoise
        >>> env = ActionNoise(gym.make("Humanoid-v5"), sigma=0.1)
        >>> _ = env.reset(seed=42)
        >>> _ = env.step(np.zeros(17, dtype=np.float32))
        >>> applied = env.unwrapped.data.ctrl  # the noisy action, within [-0.4, 0.4]
        >>> bool(np.all(np.abs(applied) <= 0.4)) and bool(np.any(applied != 0))
        True

    Args:
        env: The environment, with a bounded ``Box`` action space.
        sigma: Standard deviation as a fraction of each dimension's half-range: a number, or
            one per action dimension. 0 passes actions through (clipped).

    Raises:
        ValueError: If ``env``'s action space is not a bounded ``Box``, or ``sigma`` is not
            finite and non-negative or does not match the action shape; from ``step``, if an
            action is not finite or not of the action shape.
    """

    def __init__(self, env: gym.Env, sigma: float | ArrayLike = 0.1):
        gym.utils.RecordConstructorArgs.__init__(self, sigma=recorded(sigma))
        gym.Wrapper.__init__(self, env)
        space = env.action_space
        if not (isinstance(space, Box) and space.is_bounded()):
            raise ValueError(f"env must have a bounded Box action space, got {space}")
        self.sigma = nonnegative_array("sigma", sigma, space.shape)
        self._low = space.low.astype(np.float64)
        self._high = space.high.astype(np.float64)
        self._scale = self.sigma * (self._high - self._low) / 2
        self._dtype = space.dtype
        self._noise_rng = np.random.default_rng()
        self._stream = stream_key(self, env, _NOISE_STREAM)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Reset the environment; a ``seed`` also reseeds the noise generator."""
        result = self.env.reset(seed=seed, options=options)
        if seed is not None:
            self._noise_rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=self._stream))
        return result

    def step(self, action):
        """Step the environment with the action plus noise, clipped to the action space."""
        action = checked_action(action, self._scale.shape)
        noisy = action + self._scale * self._noise_rng.standard_normal(self._scale.shape)
        np.clip(noisy, self._low, self._high, out=noisy)
        return self.env.step(noisy.astype(self._applied_dtype(action.dtype), copy=False))

    def _applied_dtype(self, given: np.dtype) -> np.dtype:
        """The space's dtype, or a float action's where it is wider than the space's floats: rounded to them,
        a float64 action would not pass through ``sigma=0`` unchanged."""
        wider = given.kind == "f" and self._dtype.kind == "f" and given.itemsize > self._dtype.itemsize
        return given if wider else self._dtype


def _as_spec(spec: BipedSpec | dict) -> BipedSpec:
    """A BipedSpec, or one from a dict of its fields (what ``EnvSpec.from_json`` gives back)."""
    if isinstance(spec, dict):
        unknown = unknown_fields(spec, BipedSpec)
        if unknown:
            raise ValueError(f"spec has no field {unknown}")
        missing = [f.name for f in dataclasses.fields(BipedSpec) if f.name not in spec and _required(f)]
        if missing:
            raise ValueError(f"spec lacks {', '.join(missing)}, which a BipedSpec requires, got {spec!r}")
        return BipedSpec(**spec)
    if not isinstance(spec, BipedSpec):
        raise ValueError(f"spec must be a BipedSpec or a dict of its fields, got {spec!r}")
    return spec


def _required(field: dataclasses.Field) -> bool:
    """Whether a dataclass field has no default."""
    return field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING


def _pays_own_robustness(base: gym.Env) -> bool:
    """Whether ``base`` is one of the package's envs with its robustness term on."""
    return bool(getattr(base, "_use_reference", False)) and getattr(base, "_robustness_reward_weight", 0.0) != 0.0


class LIPMTrackingReward(gym.Wrapper, gym.utils.RecordConstructorArgs):
    r"""Adds the robustness term of ``bh-dyn-v0``, tracking a LIPM reference gait, to a MuJoCo biped.

    On construction the wrapper plans the LIPM gait and solves it with inverse kinematics on
    the wrapped environment's own model (:func:`bh_dyn_env.reference.generate_reference`,
    sampled at the environment's ``dt``), so the targets are consistent with the simulated
    robot. Every step it measures the whole-body CoM $c$, the two foot frames $p$ and the
    tracked joints $q$, and adds

    $$R_r = -\frac{K_r}{2}\left(w_c \lVert c - c^*\rVert^2 + w_f \sum_{feet}
    \lVert p - p^*\rVert^2 + w_j \lVert q - q^*\rVert^2\right)$$

    against the reference sample of the step count since reset (which extends periodically,
    so it never runs out). ``info`` gains ``reward_robustness``, ``tracking_error`` (the three
    squared distances) and the targets ``reference_com``, ``reference_feet`` and
    ``reference_joints``; ``reset`` puts the first targets in its ``info``.

    The reference starts from the home posture, which should stand on the floor where the
    environment's episodes start. Gymnasium's Humanoid-v5 starts from its straight-legged
    ``qpos0`` 0.1 m above the floor, from which no gait can start (straight legs cannot
    lengthen); pass the standing ``home`` of
    :func:`bh_dyn_env.envs.humanoid_model.home_posture` as below (the humanoid drops onto its
    feet in the first 0.15 s), or use ``humanoid-lipm-v0``, whose episodes start there.

    Example:
        >>> import gymnasium as gym
        >>> from bh_dyn_env.envs import humanoid_model
        >>> from bh_dyn_env.wrappers import LIPMTrackingReward
        >>> base = gym.make("Humanoid-v5")
        >>> home = humanoid_model.home_posture(base.unwrapped.model)
        >>> env = LIPMTrackingReward(base, humanoid_model.GYMNASIUM_SPEC, humanoid_model.GAIT, home=home)
        >>> _ = env.reset(seed=0)
        >>> _, reward, _, _, info = env.step(env.action_space.sample())
        >>> sorted(key for key in info if key.startswith("reward_"))
        ['reward_contact', 'reward_ctrl', 'reward_forward', 'reward_robustness', 'reward_survive']

    Args:
        env: A single-objective MuJoCo environment (``env.unwrapped`` has ``model``, ``data``
            and ``dt``).
        spec: The biped's root body, right and left foot frames (sites, colliding sphere geoms or
            bodies), leg joints (both moved by the IK and tracked) and walking direction; or a dict
            of those fields, as a JSON env spec gives it back.
        gait: Gait parameters, or a dict of fields changing the defaults; every duration must
            be a whole multiple of the env's ``dt``. By default the env's own ``gait`` where it
            has one (the package's envs), else the paper's, which suit a 0.01 s control period.
        home: The posture the reference starts from; by default ``spec.keyframe`` (``qpos0``
            without one).
        joints: The distinct hinge (or slide) joints whose angles are tracked; by default the
            env's ``tracked_joints`` where it has them (the package's envs, so the term is
            exactly theirs), else ``spec.leg_joints``.
        robustness_reward_weight: $K_r$.
        com_tracking_weight: $w_c$.
        feet_tracking_weight: $w_f$.
        joint_tracking_weight: $w_j$.

    Raises:
        ValueError: If ``env`` is not a single-objective MuJoCo environment or pays a
            robustness term of its own (the package's envs, unless made with
            ``use_reference=False``, and envs already wrapped in this wrapper), a weight is not
            finite, a name of ``spec`` is not in the model, or the gait is not reachable
            (:class:`bh_dyn_env.reference.IKError`).
    """

    def __init__(
        self,
        env: gym.Env,
        spec: BipedSpec | dict,
        gait: GaitParameters | dict | None = None,
        home: ArrayLike | None = None,
        joints: Sequence[str] | None = None,
        robustness_reward_weight: float = 20.0,
        com_tracking_weight: float = 0.02,
        feet_tracking_weight: float = 0.02,
        joint_tracking_weight: float = 0.1,
    ):
        gym.utils.RecordConstructorArgs.__init__(
            self,
            spec=spec,
            gait=gait,
            home=recorded(home),
            joints=recorded(joints),
            robustness_reward_weight=robustness_reward_weight,
            com_tracking_weight=com_tracking_weight,
            feet_tracking_weight=feet_tracking_weight,
            joint_tracking_weight=joint_tracking_weight,
        )
        gym.Wrapper.__init__(self, env)
        base = mujoco_base(env, "LIPMTrackingReward")
        if hasattr(base, "reward_space"):
            raise ValueError("env must be single-objective; its unwrapped env declares a reward_space")
        if _pays_own_robustness(base):  # its info's reward_robustness would be overwritten, the term paid twice
            raise ValueError(
                f"{type(base).__name__} pays a robustness term of its own: make it with use_reference=False "
                "(as the wrapper then restores it) or set its gait and weights instead"
            )
        refuse_stacking(LIPMTrackingReward, env)  # the same: the term paid twice, one info entry
        spec = _as_spec(spec)
        gait = as_gait(gait, getattr(base, "gait", GaitParameters()))
        weights = {
            "robustness_reward_weight": robustness_reward_weight,
            "com_tracking_weight": com_tracking_weight,
            "feet_tracking_weight": feet_tracking_weight,
            "joint_tracking_weight": joint_tracking_weight,
        }
        for name, value in weights.items():
            if not is_finite_number(value):
                raise ValueError(f"{name} must be a finite number, got {value!r}")
        if joints is None:  # the env's own where it has them (the tracker checks given ones)
            joints = getattr(base, "tracked_joints", spec.leg_joints)
        self._tracker = ReferenceTracker(base.model, base.data, spec, joints, gait, base.dt, home=home)
        self.reference = self._tracker.reference
        # -K_r / 2 times the inner weights, applied to [CoM, feet, joints] errors in one product.
        self._error_weights = (
            -0.5
            * robustness_reward_weight
            * np.array([com_tracking_weight, feet_tracking_weight, joint_tracking_weight])
        )
        self._step_index = 0

    def __setstate__(self, state: dict) -> None:
        # Pickling and deepcopy copy the tracker's views of MjData into frozen arrays, while the
        # wrapped env is made afresh (EzPickle): measure the new env's simulation instead.
        self.__dict__.update(state)
        self._tracker.bind(self.env.unwrapped.data)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Reset the environment and the reference clock; ``info`` gains the first targets."""
        observation, info = self.env.reset(seed=seed, options=options)
        self._step_index = 0
        return observation, {**info, **self._tracker.targets(0)}

    def step(self, action):
        """Step the environment and add the robustness term of the new reference sample."""
        observation, reward, terminated, truncated, info = self.env.step(action)
        self._step_index += 1
        self._tracker.ensure(self._step_index)
        tracking_error = self._tracker.errors(self._tracker.measure(), self._step_index)
        robustness = float(tracking_error.dot(self._error_weights))
        info = {
            **info,
            "reward_robustness": robustness,
            "tracking_error": tracking_error,
            **self._tracker.targets(self._step_index),
        }
        return observation, reward + robustness, terminated, truncated, info
