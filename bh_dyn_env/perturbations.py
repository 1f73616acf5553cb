"""Perturbations for robustness tests and domain randomisation, as Gymnasium wrappers.

Each wrapper draws from its own generator, seeded through ``reset(seed=...)``, so a perturbed
run reproduces exactly; without a seed the generator continues. The perturbations follow
common locomotion practice (MuJoCo Playground, legged_gym): velocity pushes, floor friction
and link mass scaling, observation noise and uneven ground. Actuator noise is
:class:`bh_dyn_env.wrappers.ActionNoise`.

A scale given as a number is applied as is (an evaluation condition); a ``(low, high)`` pair
is sampled uniformly at every reset (domain randomisation). The wrappers that write the model
put back at ``close()`` the values it held when they were made: the scales multiply them at
every reset, and the ground of ``RoughTerrain`` replaces them.
"""

from __future__ import annotations

import math
import zlib

import gymnasium as gym
import mujoco
import numpy as np

from bh_dyn_env._checks import is_finite_number, mujoco_base, nonnegative_array, real_pair
from bh_dyn_env.wrappers import recorded, refuse_stacking, stream_key

__all__ = ["FrictionScale", "MassScale", "ObservationNoise", "Push", "RoughTerrain"]

Scale = float | tuple[float, float]


def _checked_scale(scale: Scale) -> float | tuple[float, float]:
    """``scale`` as a positive float or an ordered pair of them (from a list or an array too)."""
    if is_finite_number(scale) and scale > 0:
        return float(scale)
    pair = real_pair(scale)
    if pair is None or not all(is_finite_number(v) and v > 0 for v in pair):
        raise ValueError(f"scale must be a positive number or a (low, high) pair of them, got {scale!r}")
    if pair[0] > pair[1]:
        raise ValueError(f"scale must be (low, high) with low <= high, got {scale!r}")
    return float(pair[0]), float(pair[1])


class _SeededWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """A wrapper with a private generator, reseeded from ``reset(seed=...)``.

    The wrapper's stream is a child of the seed's ``SeedSequence`` keyed by the wrapper's
    class (as :class:`bh_dyn_env.wrappers.ActionNoise` does), so it is independent of the
    environment's own reset noise drawn from the same seed; copies of one wrapper stacked on
    each other get keys of their own.
    """

    def __init__(self, env: gym.Env, **kwargs):
        gym.utils.RecordConstructorArgs.__init__(self, **{name: recorded(value) for name, value in kwargs.items()})
        gym.Wrapper.__init__(self, env)
        self._rng = np.random.default_rng()
        self._stream = stream_key(self, env, zlib.crc32(type(self).__name__.encode()))

    def _reseed(self, seed: int | None) -> None:
        if seed is not None:
            # Gymnasium's refusal of a bad seed, before a perturbation touches the model.
            gym.utils.seeding.np_random(seed)
            self._rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=self._stream))

    def _sample(self, scale: Scale, size: int | None = None) -> float | np.ndarray:
        if isinstance(scale, tuple):
            return self._rng.uniform(scale[0], scale[1], size)
        return scale if size is None else np.full(size, float(scale))


class Push(_SeededWrapper):
    """Velocity kicks of the robot's root body at a fixed interval, in a random horizontal direction.

    Args:
        env: A MuJoCo environment whose root body has a free joint.
        speed: Size of each kick (m/s), added to the root's horizontal velocity.
        interval: Time between kicks (s), rounded to whole control steps; the first comes one
            interval after reset. A kick lands at the start of the step after its interval:
            the observation each step returns is the simulation's state, and the policy meets
            the kick, unforeseen, in the step it acts on.
        root_body: The kicked body; by default ``env.unwrapped.biped_spec.root_body``.

    Example:
        >>> import gymnasium as gym
        >>> import bh_dyn_env
        >>> from bh_dyn_env.perturbations import Push
        >>> env = Push(gym.make("bh-dyn-v0"), speed=0.5, interval=1.0)
        >>> obs, info = env.reset(seed=0)
    """

    def __init__(self, env: gym.Env, speed: float = 0.5, interval: float = 2.0, root_body: str | None = None):
        if not (is_finite_number(speed) and speed >= 0):
            raise ValueError(f"speed must be a non-negative number, got {speed!r}")
        if not (is_finite_number(interval) and interval > 0):
            raise ValueError(f"interval must be a positive number, got {interval!r}")
        base = mujoco_base(env, "Push")
        super().__init__(env, speed=speed, interval=interval, root_body=root_body)
        name = root_body if root_body is not None else _default_root_body(base)
        if not isinstance(name, str):
            raise ValueError(f"root_body must be a body name, got {name!r}")
        body = mujoco.mj_name2id(base.model, mujoco.mjtObj.mjOBJ_BODY, name)
        joint = base.model.body_jntadr[body] if body >= 0 else -1
        if joint < 0 or base.model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError(f"root_body {name!r} is not a body with a free joint")
        self._dof = int(base.model.jnt_dofadr[joint])
        self._speed = speed
        self._every = max(1, round(interval / base.dt))
        self._steps = 0
        self._angle: float | None = None

    @property
    def interval_steps(self) -> int:
        """Control steps between kicks: the first kick follows this many steps after reset."""
        return self._every

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._reseed(seed)
        self._steps = 0
        self._angle = None
        return self.env.reset(seed=seed, options=options)

    def step(self, action):
        if not (self._steps and self._steps % self._every == 0):
            result = self.env.step(action)
            self._steps += 1  # after the step: a refused one does not bring the kick forward
            return result
        if self._angle is None:  # drawn once per kick, also when a step that should land it fails
            self._angle = self._rng.uniform(0, 2 * math.pi)
        qvel = self.env.unwrapped.data.qvel
        horizontal = slice(self._dof, self._dof + 2)
        before = qvel[horizontal].copy()
        qvel[horizontal] += (self._speed * math.cos(self._angle), self._speed * math.sin(self._angle))
        try:
            result = self.env.step(action)
        except Exception:
            qvel[horizontal] = before  # a step refused (a NaN action): no kick, and the next step lands it
            raise
        self._steps += 1
        self._angle = None
        return result


def _default_root_body(base: gym.Env) -> str:
    """The root body of a package env's biped; other envs must name theirs."""
    spec = getattr(base, "biped_spec", None)
    if spec is None:
        raise ValueError(f"root_body is needed: {type(base).__name__} has no biped_spec to take it from")
    return spec.root_body


class _ModelScale(_SeededWrapper):
    """Scales a model field from its nominal value at every reset, and puts the nominal value back at
    ``close()``: the model is the environment's, and a wrapper made on it later starts from nominal."""

    def __init__(self, env: gym.Env, scale: Scale):
        checked = _checked_scale(scale)
        mujoco_base(env, type(self).__name__)
        # The inner copy of a model-writing wrapper writes last, at its reset, and would undo the outer one's change.
        refuse_stacking(type(self), env)
        super().__init__(env, scale=scale)
        self._scale = checked

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._reseed(seed)
        self._apply()
        return self.env.reset(seed=seed, options=options)

    @property
    def _extremes(self) -> tuple[float, float]:
        """The smallest and largest factor the scale applies."""
        return self._scale if isinstance(self._scale, tuple) else (self._scale, self._scale)

    def close(self):
        self._restore()
        super().close()

    def _apply(self) -> None:
        raise NotImplementedError

    def _restore(self) -> None:
        raise NotImplementedError


class FrictionScale(_ModelScale):
    """Scale the sliding friction of every geom (floor and feet alike).

    MuJoCo combines two geoms' frictions with their maximum, so scaling all geoms scales the
    friction of every contact by the same factor. ``close()`` restores the nominal frictions.

    Args:
        env: A MuJoCo environment, not already wrapped in ``FrictionScale``.
        scale: Friction factor, or a ``(low, high)`` range sampled at each reset. No geom's friction
            may exceed ``mujoco.mjMAXVAL`` (1e10), MuJoCo's bound for a sane value, a cap far above
            any material's: from about 1e155 MuJoCo's contact arithmetic overflows, and every
            state turns NaN.

    Example:
        >>> import gymnasium as gym
        >>> import bh_dyn_env
        >>> from bh_dyn_env.perturbations import FrictionScale
        >>> env = FrictionScale(gym.make("bh-dyn-v0"), scale=(0.5, 1.5))
        >>> obs, info = env.reset(seed=0)
    """

    def __init__(self, env: gym.Env, scale: Scale = (0.5, 1.5)):
        super().__init__(env, scale)
        self._nominal = env.unwrapped.model.geom_friction[:, 0].copy()
        highest = self._nominal.max(initial=0.0) * self._extremes[1]
        if highest > mujoco.mjMAXVAL:
            limit = f"MuJoCo's limit mjMAXVAL ({mujoco.mjMAXVAL:g})"
            raise ValueError(f"scale {scale!r} gives a friction of {highest:.3g}, above {limit}")

    def _apply(self) -> None:
        self.env.unwrapped.model.geom_friction[:, 0] = self._nominal * self._sample(self._scale)

    def _restore(self) -> None:
        self.env.unwrapped.model.geom_friction[:, 0] = self._nominal


class MassScale(_ModelScale):
    """Scale the mass and inertia of every link; a range is sampled per link at each reset.

    ``close()`` restores the nominal masses and inertias.

    Args:
        env: A MuJoCo environment, not already wrapped in ``MassScale``.
        scale: Mass factor for all links, or a ``(low, high)`` range sampled per link. It may not
            take a link's mass or principal inertia below ``mujoco.mjMINVAL`` (1e-15), which
            MuJoCo's compiler refuses for a moving body: below it the simulation warns of a
            singular inertia matrix and steps on, unphysically. Nor may it take the robot's mass or a
            link's inertia above ``mujoco.mjMAXVAL`` (1e10), as for :class:`FrictionScale`: far above
            it the subtree masses overflow to infinity, and the observation with them.

    Example:
        >>> import gymnasium as gym
        >>> import bh_dyn_env
        >>> from bh_dyn_env.perturbations import MassScale
        >>> env = MassScale(gym.make("bh-dyn-v0"), scale=1.2)
        >>> obs, info = env.reset(seed=0)
    """

    def __init__(self, env: gym.Env, scale: Scale = (0.8, 1.2)):
        super().__init__(env, scale)
        model = env.unwrapped.model
        self._mass = model.body_mass.copy()
        self._inertia = model.body_inertia.copy()
        # Massless bodies (the world, a frame welded to a link) are the model's own and stay so.
        values = np.concatenate([self._mass, self._inertia.ravel()])
        lowest = values[values >= mujoco.mjMINVAL].min(initial=np.inf) * self._extremes[0]
        if lowest < mujoco.mjMINVAL:
            limit = f"MuJoCo's minimum for a moving body, mjMINVAL ({mujoco.mjMINVAL:g})"
            raise ValueError(f"scale {scale!r} gives a link a mass or inertia of {lowest:.3g}, below {limit}")
        # The total mass bounds every subtree's, which the observation's cinert holds.
        highest = max(self._mass.sum(), self._inertia.max(initial=0.0)) * self._extremes[1]
        if highest > mujoco.mjMAXVAL:
            limit = f"MuJoCo's limit mjMAXVAL ({mujoco.mjMAXVAL:g})"
            raise ValueError(f"scale {scale!r} gives a mass or inertia of {highest:.3g}, above {limit}")

    def _apply(self) -> None:
        # mj_setConst computes at qpos0 in the data it is given: the reset that follows overwrites that state.
        self._write(self._sample(self._scale, size=len(self._mass)), self.env.unwrapped.data)

    def _restore(self) -> None:
        # No reset follows a close: scratch data keeps the simulation's state as it was.
        model = self.env.unwrapped.model
        self._write(np.ones(len(self._mass)), mujoco.MjData(model))

    def _write(self, factors: np.ndarray, data: mujoco.MjData) -> None:
        """Nominal masses and inertias times ``factors``, and the subtree masses and other constants from them,
        computed in ``data``."""
        model = self.env.unwrapped.model
        model.body_mass[:] = self._mass * factors
        model.body_inertia[:] = self._inertia * factors[:, None]
        mujoco.mj_setConst(model, data)


class ObservationNoise(_SeededWrapper, gym.ObservationWrapper):
    """Additive Gaussian noise on every observation entry.

    Args:
        env: An environment with a ``Box`` observation space of floats.
        sigma: Standard deviation, one number or one per observation entry, at most 1% of the
            largest number of the space's dtype: NumPy's standard normal draws stay below 14 in
            size, so the noise never overflows to infinity.

    Example:
        >>> import gymnasium as gym
        >>> import bh_dyn_env
        >>> from bh_dyn_env.perturbations import ObservationNoise
        >>> env = ObservationNoise(gym.make("bh-dyn-v0"), sigma=0.01)
        >>> obs, info = env.reset(seed=0)
    """

    def __init__(self, env: gym.Env, sigma: float | np.ndarray = 0.01):
        space = env.observation_space
        if not (isinstance(space, gym.spaces.Box) and np.issubdtype(space.dtype, np.floating)):
            # Noisy floats cast back to an integer dtype would wrap around or truncate.
            raise ValueError(f"ObservationNoise needs a Box observation space of floats, got {space}")
        sigma_array = nonnegative_array("sigma", sigma, space.shape)
        limit, largest = float(np.finfo(space.dtype).max) / 100, float(sigma_array.max(initial=0.0))
        if largest > limit:
            raise ValueError(f"sigma must be at most {limit:.3g} for a {space.dtype} observation, got {largest:.3g}")
        _SeededWrapper.__init__(self, env, sigma=sigma)
        self._sigma = sigma_array

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._reseed(seed)
        obs, info = self.env.reset(seed=seed, options=options)
        return self.observation(obs), info

    def observation(self, observation: np.ndarray) -> np.ndarray:
        noisy = observation + self._rng.normal(0.0, 1.0, observation.shape) * self._sigma
        return noisy.astype(observation.dtype, copy=False)


class RoughTerrain(_SeededWrapper):
    """Uneven ground: random smooth bumps on the height field of ``scene_rough.xml``.

    The environment must be made with ``xml_file="scene_rough.xml"`` (or a model with a
    height field named ``terrain`` whose geom lies in the world body, unrotated, at z = 0).
    Bumps rise from z = 0 to at most ``height``; the ground within ``flat_radius`` of the start
    stays level, so the robot starts standing. ``close()`` restores the height field's own
    heights.

    Args:
        env: A MuJoCo environment built on a model with the ``terrain`` height field, not
            already wrapped in ``RoughTerrain``.
        height: Highest bump (m), at most the height field's elevation.
        wavelength: Typical distance between bumps (m), at least the height field's sample
            spacing.
        flat_radius: Radius of the level patch around the origin (m).

    Example:
        >>> import gymnasium as gym
        >>> import bh_dyn_env
        >>> from bh_dyn_env.perturbations import RoughTerrain
        >>> env = RoughTerrain(gym.make("bh-dyn-v0", xml_file="scene_rough.xml"), height=0.03)
        >>> obs, info = env.reset(seed=0)
    """

    def __init__(self, env: gym.Env, height: float = 0.03, wavelength: float = 0.4, flat_radius: float = 0.8):
        model = mujoco_base(env, "RoughTerrain").model
        refuse_stacking(type(self), env)  # the inner copy would write its ground over the outer one's at reset
        hfield = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_HFIELD, "terrain")
        if hfield < 0:
            raise ValueError(
                "RoughTerrain needs a height field named 'terrain': make the env with xml_file='scene_rough.xml'"
            )
        geom = _terrain_geom(model, hfield)
        elevation = float(model.hfield_size[hfield, 2])
        if not (is_finite_number(height) and 0 <= height <= elevation):
            raise ValueError(f"height must be in [0, {elevation}] (the height field's elevation), got {height!r}")
        # Bumps finer than the height field's samples cannot be drawn (and their grid would not fit in memory).
        spacing = max(
            2 * float(model.hfield_size[hfield, 0]) / (int(model.hfield_ncol[hfield]) - 1),  # along x
            2 * float(model.hfield_size[hfield, 1]) / (int(model.hfield_nrow[hfield]) - 1),  # along y
        )
        if not (is_finite_number(wavelength) and wavelength >= spacing):
            raise ValueError(
                f"wavelength must be at least the height field's sample spacing ({spacing:.3g} m), got {wavelength!r}"
            )
        if not (is_finite_number(flat_radius) and flat_radius >= 0):
            raise ValueError(f"flat_radius must be a non-negative number, got {flat_radius!r}")
        super().__init__(env, height=height, wavelength=wavelength, flat_radius=flat_radius)
        self._hfield = hfield
        self._height = height
        self._wavelength = wavelength
        self._flat_radius = flat_radius
        self._elevation = elevation
        self._grid = self._cell_centres(model, geom)
        start = model.hfield_adr[hfield]
        self._samples = slice(start, start + int(model.hfield_nrow[hfield]) * int(model.hfield_ncol[hfield]))
        self._own_heights = model.hfield_data[self._samples].copy()

    def _cell_centres(self, model: mujoco.MjModel, geom: int) -> tuple[np.ndarray, np.ndarray]:
        """World x (columns) and y (rows) of the height field's samples."""
        rx, ry = model.hfield_size[self._hfield, :2]
        cx, cy = model.geom_pos[geom, :2]
        nrow, ncol = model.hfield_nrow[self._hfield], model.hfield_ncol[self._hfield]
        return cx + np.linspace(-rx, rx, ncol), cy + np.linspace(-ry, ry, nrow)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._reseed(seed)
        self._regenerate()
        return self.env.reset(seed=seed, options=options)

    def _regenerate(self) -> None:
        """Bilinearly interpolated random heights on a coarse grid, level near the start."""
        x, y = self._grid
        coarse_x = np.arange(x[0], x[-1] + self._wavelength, self._wavelength)
        coarse_y = np.arange(y[0], y[-1] + self._wavelength, self._wavelength)
        coarse = self._rng.uniform(0.0, 1.0, (len(coarse_y), len(coarse_x)))
        rows = np.array([np.interp(x, coarse_x, row) for row in coarse])
        heights = np.array([np.interp(y, coarse_y, col) for col in rows.T]).T * self._height
        distance = np.hypot(*np.meshgrid(x, y))
        heights *= np.clip((distance - self._flat_radius) / self._wavelength, 0.0, 1.0)
        # Stored heights are fractions of the elevation; rows run along y, columns along x.
        self.env.unwrapped.model.hfield_data[self._samples] = (heights / self._elevation).ravel()
        self._upload()

    def close(self):
        self.env.unwrapped.model.hfield_data[self._samples] = self._own_heights
        super().close()

    def _upload(self) -> None:
        """Refresh the height field in an open rendering context, if any."""
        renderer = getattr(self.env.unwrapped, "mujoco_renderer", None)
        for viewer in getattr(renderer, "_viewers", {}).values():
            mujoco.mjr_uploadHField(self.env.unwrapped.model, viewer.con, self._hfield)


def _terrain_geom(model: mujoco.MjModel, hfield: int) -> int:
    """The geom of the ``terrain`` height field, or a ValueError unless it lies level in the world at z = 0, as
    the bumps are drawn: their grid is laid out in world coordinates, rising from the floor the robot starts on."""
    geoms = np.flatnonzero((model.geom_type == mujoco.mjtGeom.mjGEOM_HFIELD) & (model.geom_dataid == hfield))
    if len(geoms) == 0:
        raise ValueError("RoughTerrain needs a geom of the 'terrain' height field: no geom of the model uses it")
    geom = int(geoms[0])
    body, pos, quat = int(model.geom_bodyid[geom]), model.geom_pos[geom].tolist(), model.geom_quat[geom].tolist()
    if not (body == 0 and pos[2] == 0 and quat == [1, 0, 0, 0]):
        raise ValueError(
            "RoughTerrain needs the 'terrain' height field's geom in the world body, unrotated and at z = 0, "
            f"got body {body}, pos {pos}, quat {quat}"
        )
    return geom
