"""The 3D linear inverted pendulum gait: CoM, footholds and swing-foot paths.

Planning happens in a local frame whose ``x`` axis points forward and whose ``y`` axis
points to the robot's left; :class:`GaitPlan` maps the samples to the world.

* Single support: the 3D-LIPM about the stance foot, in closed form,
  ``x(t) = p + (x0 - p) cosh(t/Tc) + Tc x0' sinh(t/Tc)`` with ``Tc = sqrt(z_c / g)``.
* Double support: a 4th-order polynomial per axis that matches position, velocity and
  acceleration at the end of single support and position and velocity at the start of
  the next one.
* Footholds: walking primitives (Kajita et al., *Introduction to Humanoid Robotics*,
  Sec. 4.2) extended with the double-support phase. The paper's code corrects each foothold
  with Kajita's modified foot placement, weights ``(a, b) = (4, 6)``; that correction moves a
  foothold only for a CoM that has left the primitive, and this plan places the first step from
  the CoM's state after the launch and keeps the CoM on the primitive from then on, so the
  footholds are the primitive's and take no weights.

The plan starts at rest in the home posture: a launch phase (double support) brings the CoM
onto the periodic walking cycle, two transition steps follow, and from the third step on
the gait repeats every two steps, shifted forward by two step lengths.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from bh_dyn_env._checks import finite_array, is_finite_number, unknown_fields

__all__ = ["GaitParameters", "GaitPlan", "plan_gait"]

RIGHT, LEFT = 0, 1
MAX_PLAN_SAMPLES = 1_000_000
"""Most samples in a plan (launch and four steps): 10,000 s at the envs' 0.01 s."""
OMEGA_T_RANGE = (1e-3, 50.0)
"""Single support in LIPM time constants: the default gait's is 2.8."""
LEVEL_TOLERANCE = 1e-6
"""Most height difference (m) of the home soles: the gait is planned on flat ground, from both feet."""


@dataclass(frozen=True)
class GaitParameters:
    """Parameters of the LIPM walking gait.

    The defaults are the paper's (its code's T_sup, T_dbl, step, feet spacing and swing
    height), except ``com_height``, which the paper does not state: 0.81 m is, to the
    centimetre, the highest CoM plane at which our biped reaches 0.4 m steps within its joint
    limits (the plan is kinematic: ``benchmarks/reference_accuracy.py`` prints the torque it
    needs); and ``launch_duration``, ours, as the paper does not say how its gait starts from
    rest.

    Attributes:
        step_length: Forward distance between consecutive footholds (m).
        step_width: Lateral distance between the left and right footholds (m). The first step pivots on
            the right foot where it stands at home, so the walk's midline lies half of it to that foot's left.
        single_support: Duration of each single-support phase (s).
        double_support: Duration of each double-support phase (s).
        com_height: Height of the CoM plane above the soles during walking (m); ``None``
            keeps the height of the CoM in the home posture.
        swing_height: Peak height of the swing foot above the floor (m).
        launch_duration: Duration of the initial double support that starts the CoM
            moving from rest (s).
        gravity: Gravitational acceleration (m/s^2).
    """

    step_length: float = 0.4
    step_width: float = 0.455
    single_support: float = 0.8
    double_support: float = 0.2
    com_height: float | None = 0.81
    swing_height: float = 0.1
    launch_duration: float = 1.0
    gravity: float = 9.81

    def __post_init__(self) -> None:
        positive = ("single_support", "double_support", "launch_duration", "gravity")
        for name in positive:
            value = getattr(self, name)
            if not (is_finite_number(value) and value > 0):
                raise ValueError(f"GaitParameters.{name} must be a positive number, got {value!r}")
        for name in ("step_length", "swing_height"):
            value = getattr(self, name)
            if not (is_finite_number(value) and value >= 0):
                raise ValueError(f"GaitParameters.{name} must be a non-negative number, got {value!r}")
        if not (is_finite_number(self.step_width) and self.step_width > 0):
            raise ValueError(f"GaitParameters.step_width must be a positive number, got {self.step_width!r}")
        if self.com_height is not None and not (is_finite_number(self.com_height) and self.com_height > 0):
            raise ValueError(f"GaitParameters.com_height must be a positive number or None, got {self.com_height!r}")
        # Plain floats, whatever the caller's types (NumPy scalars, YAML integers): the parameters
        # compare, hash and fingerprint by value.
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if value is not None:
                object.__setattr__(self, field.name, float(value))

    def replace(self, **changes) -> GaitParameters:
        """Return a copy with some fields changed."""
        return dataclasses.replace(self, **changes)


def as_gait(gait: GaitParameters | dict | None, default: GaitParameters) -> GaitParameters:
    """The gait parameters from an instance, a dict of fields changing ``default`` (as YAML configs give) or None."""
    if gait is None:
        return default
    if isinstance(gait, GaitParameters):
        return gait
    if isinstance(gait, dict):
        unknown = unknown_fields(gait, GaitParameters)
        if unknown:
            raise ValueError(f"gait has no parameter {unknown}")
        return default.replace(**gait)
    raise ValueError(f"gait must be a GaitParameters, a dict of its fields or None, got {gait!r}")


@dataclass(frozen=True)
class GaitPlan:
    """Task-space samples of the gait, every ``dt`` seconds, in the world frame.

    The first ``periodic_start`` samples are the launch and the two transition steps; samples
    from ``periodic_start`` on form one period of ``period`` samples that repeats, each
    repetition shifted by ``stride``.

    Attributes:
        dt: Sampling period (s).
        com: CoM positions, shape ``(n, 3)``.
        com_vel: CoM velocities, shape ``(n, 3)``.
        com_acc: CoM accelerations, shape ``(n, 3)``.
        feet: Sole positions of the right and left foot, shape ``(n, 2, 3)``.
        stance: Which feet bear weight, shape ``(n, 2)``; both in double support.
        footholds: The planned footholds in order of use, shape ``(m, 3)``, the first
            two being the home positions of the right and left foot.
        omega: LIPM natural frequency ``sqrt(g / z_c)`` (1/s).
        periodic_start: Index of the first sample of the repeating period.
        period: Number of samples in one period (two steps).
        stride: World displacement from one period to the next, shape ``(3,)``.
    """

    dt: float
    com: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray
    feet: np.ndarray
    stance: np.ndarray
    footholds: np.ndarray
    omega: float
    periodic_start: int
    period: int
    stride: np.ndarray


def _checked_plan_arguments(gait, dt, home_com, home_feet, forward):
    """The arguments of :func:`plan_gait` as a gait and float arrays, or a ValueError naming the bad one."""
    if not isinstance(gait, GaitParameters):
        raise ValueError(f"gait must be a GaitParameters, got {type(gait).__name__}")
    if not (is_finite_number(dt) and dt > 0):
        raise ValueError(f"dt must be a positive number, got {dt!r}")
    home_com = finite_array("home_com", home_com, (3,))
    home_feet = finite_array("home_feet", home_feet, (2, 3))
    forward = finite_array("forward", forward, (3,))
    if forward[2] != 0 or not forward.any():
        raise ValueError(f"forward must be a nonzero horizontal vector, got {forward!r}")
    return gait, float(dt), home_com, home_feet, forward


def _local_frame(
    home_com: np.ndarray, home_feet: np.ndarray, forward: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The planning frame: its world-to-local rows (forward, left), its origin (the middle of the
    home soles), and the home soles' and CoM's local xy."""
    if abs(home_feet[RIGHT, 2] - home_feet[LEFT, 2]) > LEVEL_TOLERANCE:
        # Both soles would be planned at their mean height, and the first sample would not be the home posture.
        raise ValueError(
            f"the home soles must stand at one height, as the gait is planned on flat ground: they stand at "
            f"z={home_feet[RIGHT, 2]:.6g} m (right) and z={home_feet[LEFT, 2]:.6g} m (left)"
        )
    left = np.cross([0.0, 0.0, 1.0], forward)
    to_local = np.stack([forward, left])  # rows: local x, local y in world coordinates
    origin = home_feet.mean(axis=0)
    feet0 = (home_feet - origin) @ to_local.T  # (2, 2) local xy of right, left
    com0 = (home_com - origin) @ to_local.T
    if feet0[LEFT, 1] <= feet0[RIGHT, 1]:
        raise ValueError(
            f"the left foot must be on the robot's left of the right foot in the home posture, as seen facing "
            f"forward={forward.tolist()}: the home soles stand at {home_feet[RIGHT].round(3).tolist()} m (right) "
            f"and {home_feet[LEFT].round(3).tolist()} m (left); check forward, or the order of the feet (right, left)"
        )
    return to_local, origin, feet0, com0


def _phase_samples(gait: GaitParameters, dt: float, zc: float, n_steps: int) -> tuple[int, int, int, int]:
    """Samples in the launch, each single support, each double support and the whole plan, or a
    ValueError naming the durations when the plan would be too long or the pendulum's closed form fails."""
    seconds = gait.launch_duration + n_steps * (gait.single_support + gait.double_support)
    # In floats, as the count of a tiny dt overflows them as an integer; half a sample absorbs rounding.
    if seconds / dt > MAX_PLAN_SAMPLES + 0.5:
        raise ValueError(
            f"GaitParameters launch_duration, single_support and double_support span {seconds:.6g} s, more "
            f"samples of dt={dt} than the {MAX_PLAN_SAMPLES:,} a plan holds"
        )
    n_launch = _samples(gait.launch_duration, dt, "launch_duration")
    n_single = _samples(gait.single_support, dt, "single_support")
    n_double = _samples(gait.double_support, dt, "double_support")
    n_total = n_launch + n_steps * (n_single + n_double)
    T = n_single * dt
    constants = T * math.sqrt(gait.gravity / zc)
    low, high = OMEGA_T_RANGE
    if not low <= constants <= high:
        # Beyond these the closed form's cosh overflows, or its tanh(omega T / 2) divides as zero.
        raise ValueError(
            f"GaitParameters single_support={T:.6g} s lasts {constants:.3g} LIPM time constants "
            f"sqrt(com_height / gravity) = sqrt({zc:.6g} / {gait.gravity:.6g}); the plan needs {low} to {high}"
        )
    return n_launch, n_single, n_double, n_total


def _com_height(n_total: int, n_launch: int, dt: float, z0: float, zc: float) -> tuple[np.ndarray, ...]:
    """CoM height, vertical speed and acceleration: a min-jerk change from the home height ``z0``
    to ``zc`` during the launch, then ``zc``."""
    com_z = np.full(n_total, zc)
    vel_z = np.zeros(n_total)
    acc_z = np.zeros(n_total)
    TL = n_launch * dt
    tau = np.arange(n_launch) * dt / TL
    blend, dblend = _min_jerk(tau)
    com_z[:n_launch] = z0 + (zc - z0) * blend
    vel_z[:n_launch] = (zc - z0) * dblend / TL
    acc_z[:n_launch] = (zc - z0) * (60 * tau - 180 * tau**2 + 120 * tau**3) / TL**2
    return com_z, vel_z, acc_z


def _samples(duration: float, dt: float, name: str) -> int:
    """Number of samples in a phase; phases must last a whole number of samples."""
    n = round(duration / dt)
    if n < 1 or abs(n * dt - duration) > 1e-9:
        raise ValueError(
            f"GaitParameters.{name}={duration} is not a whole multiple of the sampling period dt={dt} "
            "(an environment's dt is frame_skip times the model's timestep)"
        )
    return n


def _quartic(p0, v0, a0, p1, v1, duration):
    """Coefficients (lowest order first) of the quartic from (p0, v0, a0) to (p1, v1)."""
    T = duration
    c0, c1, c2 = p0, v0, 0.5 * a0
    # Remaining unknowns c3, c4 from the end position and velocity.
    rhs_p = p1 - (c0 + c1 * T + c2 * T**2)
    rhs_v = v1 - (c1 + 2 * c2 * T)
    c4 = (rhs_v * T - 3 * rhs_p) / T**4
    c3 = (rhs_p - c4 * T**4) / T**3
    return np.array([c0, c1, c2, c3, c4])


def _poly_eval(coeffs: np.ndarray, tau: np.ndarray):
    """Position, velocity and acceleration of polynomial(s) with coefficients ``(order+1, ...)``."""
    powers = tau[:, None] ** np.arange(coeffs.shape[0])
    pos = powers @ coeffs
    k = np.arange(1, coeffs.shape[0])
    vel = powers[:, :-1] @ (coeffs[1:] * k[:, None])
    k2 = np.arange(2, coeffs.shape[0])
    acc = powers[:, :-2] @ (coeffs[2:] * (k2 * (k2 - 1))[:, None])
    return pos, vel, acc


class _Pendulum:
    """Closed-form LIPM about a fixed pivot, for a phase of ``T`` seconds."""

    def __init__(self, omega: float, T: float):
        self.omega = omega
        self.C = math.cosh(omega * T)
        self.S = math.sinh(omega * T)

    def forward(self, x0, v0, p):
        """State after the phase, from state ``(x0, v0)`` about pivot ``p``."""
        w, C, S = self.omega, self.C, self.S
        return p + (x0 - p) * C + v0 / w * S, (x0 - p) * w * S + v0 * C

    def backward(self, x1, v1, p):
        """State at the start of the phase that ends in ``(x1, v1)`` about pivot ``p``."""
        w, C, S = self.omega, self.C, self.S
        return p + (x1 - p) * C - v1 / w * S, -(x1 - p) * w * S + v1 * C

    def sample(self, x0, v0, p, tau):
        """Position, velocity and acceleration at times ``tau`` into the phase."""
        w = self.omega
        ch, sh = np.cosh(w * tau)[:, None], np.sinh(w * tau)[:, None]
        pos = p + (x0 - p) * ch + v0 / w * sh
        vel = (x0 - p) * w * sh + v0 * ch
        return pos, vel, w**2 * (pos - p)


def _min_jerk(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Min-jerk blend 0 -> 1 and its derivative (per unit phase) at phases ``tau`` in [0, 1]."""
    return tau**3 * (10 - 15 * tau + 6 * tau**2), 30 * tau**2 * (1 - tau) ** 2


def plan_gait(
    gait: GaitParameters,
    dt: float,
    home_com: np.ndarray,
    home_feet: np.ndarray,
    forward: np.ndarray,
) -> GaitPlan:
    """Plan the LIPM gait from rest in the home posture.

    Args:
        gait: Gait parameters.
        dt: Sampling period (s); every phase must last a whole number of samples.
        home_com: World CoM position in the home posture, shape ``(3,)``.
        home_feet: World sole positions of the right and left foot at home, shape ``(2, 3)``.
        forward: Walking direction, a horizontal world vector.

    Returns:
        The sampled plan, whose first sample is the home posture.

    Raises:
        ValueError: Naming the argument or gait parameters, for a bad argument, home soles more
            than ``LEVEL_TOLERANCE`` apart in height, phases that are not whole numbers of
            samples, a plan of over ``MAX_PLAN_SAMPLES`` samples, or a single support outside
            ``OMEGA_T_RANGE`` LIPM time constants.
    """
    gait, dt, home_com, home_feet, forward = _checked_plan_arguments(gait, dt, home_com, home_feet, forward)
    forward = forward / np.linalg.norm(forward)
    to_local, origin, feet0, com0 = _local_frame(home_com, home_feet, forward)
    z0 = float(home_com[2] - origin[2])
    zc = z0 if gait.com_height is None else gait.com_height
    if zc <= 0:
        raise ValueError(
            f"the CoM must be above the soles: com_height is None and the home CoM is {z0:.3g} m above them"
        )
    omega = math.sqrt(gait.gravity / zc)
    n_steps = 4  # two transition steps, then one period of two steps
    n_launch, n_single, n_double, n_total = _phase_samples(gait, dt, zc, n_steps)
    T, Td, TL = n_single * dt, n_double * dt, n_launch * dt
    pendulum = _Pendulum(omega, T)
    half_t = math.tanh(omega * T / 2)

    # Walking primitives with double support: the CoM leaves single support at (+x_bar, v_bar)
    # from the stance foot and crosses double support at about that speed, so a step of
    # length s is covered as 2 x_bar + v_bar Td; laterally likewise with the step width.
    x_bar = gait.step_length / (2 + Td * omega / half_t)
    v_bar = x_bar * omega / half_t
    y_bar = gait.step_width / (2 + Td * omega * half_t)
    vy_bar = y_bar * omega * half_t
    # The walk's midline, step_width / 2 from the right foot where it stands: the first step pivots there,
    # so a width other than the home spacing moves the midline, not that foot.
    y_mid = feet0[RIGHT, 1] + gait.step_width / 2

    # Step 1: the right foot stays where it stands. Laterally the CoM must leave this step
    # exactly on the primitive of the next one; sagittally it must reach v_bar, starting from
    # the state a uniform push over the launch would give (x_s = v_s TL / 2).
    foothold2_y = y_mid + gait.step_width / 2
    y_end = foothold2_y - y_bar - vy_bar * Td
    y_start, vy_start = pendulum.backward(y_end, vy_bar, feet0[RIGHT, 1])
    vx_start = v_bar / (pendulum.C + omega * pendulum.S * TL / 2)
    x_start = feet0[RIGHT, 0] + vx_start * TL / 2
    x, v = np.array([x_start, y_start]), np.array([vx_start, vy_start])

    com_xy = np.empty((n_total, 2))
    vel_xy = np.empty((n_total, 2))
    acc_xy = np.empty((n_total, 2))
    feet_local = np.zeros((n_total, 2, 3))
    in_stance = np.ones((n_total, 2), dtype=bool)

    rows = slice(0, n_launch)
    launch = np.stack([_quartic(com0[i], 0.0, 0.0, x[i], v[i], TL) for i in range(2)], axis=1)
    com_xy[rows], vel_xy[rows], acc_xy[rows] = _poly_eval(launch, np.arange(n_launch) * dt)
    feet_local[rows, :, :2] = feet0

    footholds = [feet0[RIGHT], feet0[LEFT]]
    planted = [feet0[RIGHT], feet0[LEFT]]  # where each foot stands now
    side = RIGHT  # the stance foot
    k = n_launch
    tau_single = np.arange(n_single) * dt
    tau_double = np.arange(n_double) * dt
    for step in range(n_steps):
        pivot, swing = planted[side], 1 - side
        x1, v1 = pendulum.forward(x, v, pivot)
        x2, v2 = x1 + v1 * Td, v1  # where the next single support starts

        # Next foothold: the primitive's, x_bar ahead of the CoM where the next single support starts.
        if step == 0:
            foothold = np.array([x2[0] + x_bar, foothold2_y])
        else:
            foothold = np.array(
                [foothold[0] + gait.step_length, y_mid + (0.5 if swing == LEFT else -0.5) * gait.step_width]
            )
        footholds.append(foothold)

        rows = slice(k, k + n_single)
        com_xy[rows], vel_xy[rows], acc_xy[rows] = pendulum.sample(x, v, pivot, tau_single)
        phase = tau_single / T
        blend, _ = _min_jerk(phase)
        feet_local[rows, side, :2] = pivot
        feet_local[rows, swing, :2] = planted[swing] + (foothold - planted[swing]) * blend[:, None]
        feet_local[rows, swing, 2] = gait.swing_height * 64 * phase**3 * (1 - phase) ** 3
        in_stance[rows, swing] = False
        k += n_single

        planted[swing] = foothold
        a1 = omega**2 * (x1 - pivot)
        ds = np.stack([_quartic(x1[i], v1[i], a1[i], x2[i], v2[i], Td) for i in range(2)], axis=1)
        rows = slice(k, k + n_double)
        com_xy[rows], vel_xy[rows], acc_xy[rows] = _poly_eval(ds, tau_double)
        feet_local[rows, :, :2] = planted
        k += n_double
        x, v, side = x2, v2, swing

    com_z, vel_z, acc_z = _com_height(n_total, n_launch, dt, z0, zc)

    def to_world(xy: np.ndarray) -> np.ndarray:
        return xy @ to_local

    com = origin + to_world(com_xy)
    com[:, 2] = origin[2] + com_z
    com_vel = to_world(vel_xy)
    com_vel[:, 2] = vel_z
    com_acc = to_world(acc_xy)
    com_acc[:, 2] = acc_z
    feet = origin + feet_local[..., :2] @ to_local
    feet[..., 2] = origin[2] + feet_local[..., 2]
    holds = origin + np.asarray(footholds) @ to_local
    holds[:, 2] = origin[2]
    return GaitPlan(
        dt=dt,
        com=com,
        com_vel=com_vel,
        com_acc=com_acc,
        feet=feet,
        stance=in_stance,
        footholds=holds,
        omega=omega,
        periodic_start=n_launch + 2 * (n_single + n_double),
        period=2 * (n_single + n_double),
        stride=2 * gait.step_length * forward,
    )
