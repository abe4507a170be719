"""References: a quintic point-to-point move and a constant hold (Trajectory), a spline through
joint waypoints (JointSpline), and task-space paths through inverse kinematics (TipCircle, TipPath).

A Trajectory is a start pose plus moves that run one after another; between and after the moves
the reference holds still. Every reference's `sample(times)` returns q_ref, qd_ref, qdd_ref, each
(N, n) for an arm of n joints, and has `q0_rad` (the pose at t = 0) and `end_s` (when it stops moving).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validation import as_tuple, checked, finite_float, joint_vector, positive_float, set_fields, tupled, vector
from ..errors import ConfigError

QUINTIC_PEAK_SPEED = 15.0 / 8.0  # peak of ds/dtau for s = 10 tau^3 - 15 tau^4 + 6 tau^5


def _quintic(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """s, ds/dtau, d2s/dtau2 of the minimum-jerk blend, tau clipped to [0, 1]."""
    tau = np.clip(tau, 0.0, 1.0)
    s = tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
    ds = 30.0 * tau ** 2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return s, ds, dds


def ptp_duration(q_start: np.ndarray, q_goal: np.ndarray, speed_limits_rad_s: np.ndarray) -> float:
    """Shortest quintic duration whose peak joint speed stays within the given limits."""
    return float(np.max(QUINTIC_PEAK_SPEED * np.abs(np.asarray(q_goal) - q_start) / speed_limits_rad_s))


@dataclass(frozen=True)
class PTPMove:
    """Quintic (minimum-jerk) point-to-point move, at rest at both ends.

    Parameters
    ----------
    start_s : float
        When the move starts, s, >= 0.
    duration_s : float
        How long it lasts, s, > 0.
    goal_rad : array_like, shape (n,)
        The joint values it ends at, rad (m for a prismatic joint).

    Raises
    ------
    ConfigError
        If a time is out of its range or goal_rad is not a non-empty list of finite numbers.
    """

    start_s: float
    duration_s: float
    goal_rad: tuple[float, ...]

    def __post_init__(self) -> None:
        checked(self, "start_s", finite_float, low=0.0)
        checked(self, "duration_s", positive_float)
        checked(self, "goal_rad", tupled(joint_vector))

    @property
    def end_s(self) -> float:
        """When the move ends, s."""
        return self.start_s + self.duration_s


@dataclass(frozen=True)
class Trajectory:
    """Joint reference: a start pose and moves that run one after another; no moves is a constant hold.

    Between and after the moves the reference holds still.

    Parameters
    ----------
    q0_rad : array_like, shape (n,)
        The pose at t = 0, rad (m for a prismatic joint).
    moves : sequence of PTPMove, default ()
        The moves in time order, not overlapping, each with n goal values.

    Raises
    ------
    ConfigError
        If q0_rad is not finite numbers, a move's goal has another length, or two moves overlap.
    """

    q0_rad: tuple[float, ...]
    moves: tuple[PTPMove, ...] = ()

    def __post_init__(self) -> None:
        checked(self, "q0_rad", tupled(joint_vector))
        set_fields(self, moves=tuple(self.moves))
        for move in self.moves:
            if len(move.goal_rad) != len(self.q0_rad):
                raise ConfigError(f"a move's goal_rad has {len(move.goal_rad)} values but q0_rad has "
                                  f"{len(self.q0_rad)} (one per joint)")
        for before, after in zip(self.moves, self.moves[1:]):
            if after.start_s < before.end_s:
                raise ConfigError(f"trajectory moves overlap: one starts at {after.start_s} s before "
                                  f"the previous one ends at {before.end_s} s")

    @property
    def end_s(self) -> float:
        """Time at which the last move ends (0 for a hold)."""
        return self.moves[-1].end_s if self.moves else 0.0

    def sample(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q_ref (rad), qd_ref (rad/s), qdd_ref (rad/s^2), each (N, n), at the given times."""
        t = np.asarray(times_s, dtype=np.float64)[:, None]
        q = np.broadcast_to(np.array(self.q0_rad), (t.shape[0], len(self.q0_rad))).copy()
        qd = np.zeros_like(q)
        qdd = np.zeros_like(q)
        start = np.array(self.q0_rad)
        for move in self.moves:
            goal = np.array(move.goal_rad)
            delta = goal - start
            s, ds, dds = _quintic((t - move.start_s) / move.duration_s)
            active = t >= move.start_s
            q = np.where(active, start + delta * s, q)
            qd = np.where(active, delta * ds / move.duration_s, qd)
            qdd = np.where(active, delta * dds / move.duration_s ** 2, qdd)
            start = goal
        return q, qd, qdd


def _knots(name: str, times_s: object, values: object, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Validated knot times (n,) (from >= 0, strictly increasing, n >= 2) and values (n, width)."""
    t = np.asarray(times_s, dtype=np.float64)
    y = np.asarray(values, dtype=np.float64)
    if t.ndim != 1 or len(t) < 2:
        raise ConfigError(f"{name}: times_s must list at least two times, got {times_s!r}")
    if y.shape != (len(t), width):
        raise ConfigError(f"{name}: expected {len(t)} points of {width} values (one per time), got shape {y.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        raise ConfigError(f"{name}: times and points must be finite")
    if t[0] < 0.0 or np.any(np.diff(t) <= 0.0):
        raise ConfigError(f"{name}: times_s must start at or after 0 and increase strictly, got {t.tolist()}")
    return t, y


def _clamped_cubic(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Second derivatives (n, k) at the knots of the C2 cubic spline through (t, y) with zero slope at
    both ends (the tridiagonal system of the clamped spline, solved densely: n is small)."""
    n = len(t)
    h = np.diff(t)
    slope = np.diff(y, axis=0) / h[:, None]
    a = np.zeros((n, n))
    rhs = np.zeros_like(y)
    a[0, :2] = 2.0 * h[0], h[0]
    rhs[0] = 6.0 * slope[0]
    a[-1, -2:] = h[-1], 2.0 * h[-1]
    rhs[-1] = -6.0 * slope[-1]
    for i in range(1, n - 1):
        a[i, i - 1:i + 2] = h[i - 1], 2.0 * (h[i - 1] + h[i]), h[i]
        rhs[i] = 6.0 * (slope[i] - slope[i - 1])
    return np.linalg.solve(a, rhs)


def _spline_sample(t: np.ndarray, y: np.ndarray, m: np.ndarray, times: np.ndarray):
    """Value, first and second derivative of the spline (knots t, values y, second derivatives m)
    at `times`; before the first knot and after the last it holds the end value at rest."""
    x = np.clip(np.asarray(times, dtype=np.float64), t[0], t[-1])
    i = np.clip(np.searchsorted(t, x, side="right") - 1, 0, len(t) - 2)
    h = (t[i + 1] - t[i])[:, None]
    s = (x - t[i])[:, None]
    m0, m1 = m[i], m[i + 1]
    b = (y[i + 1] - y[i]) / h - h * (2.0 * m0 + m1) / 6.0
    d = (m1 - m0) / (6.0 * h)
    value = y[i] + b * s + 0.5 * m0 * s ** 2 + d * s ** 3
    rate = b + m0 * s + 3.0 * d * s ** 2
    curvature = m0 + 6.0 * d * s
    times = np.asarray(times)[:, None]
    before, after = times < t[0], times > t[-1]
    value = np.where(before, y[0], np.where(after, y[-1], value))
    outside = before | after
    return value, np.where(outside, 0.0, rate), np.where(outside, 0.0, curvature)


@dataclass(frozen=True)
class JointSpline:
    """Joint reference through waypoints: q(times_s[i]) = q_rad[i], the C2 cubic spline with zero
    velocity at the first and last waypoint; qd_ref and qdd_ref are its exact derivatives (the
    acceleration steps at the two ends, where the arm is at rest). Holds the first pose before
    times_s[0] and the last after times_s[-1]."""

    times_s: tuple[float, ...]
    q_rad: tuple[tuple[float, ...], ...]
    _m: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        width = np.shape(self.q_rad)[1] if np.ndim(self.q_rad) == 2 else 0
        t, y = _knots("joint waypoints", self.times_s, self.q_rad, max(width, 1))
        set_fields(self, times_s=tuple(t.tolist()), q_rad=tuple(tuple(row) for row in y.tolist()),
                   _m=_clamped_cubic(t, y))

    @property
    def end_s(self) -> float:
        return self.times_s[-1]

    @property
    def q0_rad(self) -> tuple[float, ...]:
        return self.q_rad[0]

    def sample(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return _spline_sample(np.array(self.times_s), np.array(self.q_rad), self._m, np.atleast_1d(times_s))


class _TaskSpaceReference:
    """A tip path p(t), p_dot(t) (subclasses give `_point`) turned into joint references: q by inverse
    kinematics (closed form, elbow-up branch, for a PUMA-like arm; otherwise numerical, each sample
    starting from the previous one's solution, the first from `seed_q_rad`, default the middle of the
    limits), qd = J^+ p_dot (the least-norm joint velocity), qdd by central differences of qd
    (h = 1e-5 s)."""

    robot: object
    seed_q_rad: tuple[float, ...] | None

    def _point(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    @property
    def q0_rad(self) -> tuple[float, ...]:
        from ..model.kinematics import inverse_kinematics

        start = self.seed_q_rad if self.robot.geometry is None else None
        return as_tuple(inverse_kinematics(self.robot, self._point(np.array([0.0]))[0][0], q_start=start))

    def _joint(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from ..model.kinematics import inverse_kinematics, tip_jacobian

        p, p_dot = self._point(t)
        q = np.empty((len(p), self.robot.n_joints))
        start = None if self.robot.geometry is not None else np.array(self.q0_rad)
        for k, pk in enumerate(p):
            q[k] = inverse_kinematics(self.robot, pk, q_start=start)
            start = None if start is None else q[k]
        qd = np.array([np.linalg.lstsq(tip_jacobian(self.robot, qk), vk, rcond=None)[0] for qk, vk in zip(q, p_dot)])
        return q, qd

    def sample(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.atleast_1d(np.asarray(times_s, dtype=np.float64))
        q, qd = self._joint(t)
        h = 1e-5
        _, qd_plus = self._joint(t + h)
        _, qd_minus = self._joint(t - h)
        return q, qd, (qd_plus - qd_minus) / (2.0 * h)


@dataclass(frozen=True)
class TipPath(_TaskSpaceReference):
    """The tip through waypoints tip_m[i] (base frame, m) at times_s[i]: the C2 cubic spline in task
    space with zero velocity at both ends, followed through inverse kinematics (_TaskSpaceReference).
    A waypoint or a stretch out of the arm's reach, or through a singular pose, is refused when built."""

    robot: object
    times_s: tuple[float, ...]
    tip_m: tuple[tuple[float, float, float], ...]
    _m: np.ndarray = field(init=False, repr=False, compare=False)
    seed_q_rad: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        t, y = _knots("tip waypoints", self.times_s, self.tip_m, 3)
        set_fields(self, times_s=tuple(t.tolist()), tip_m=tuple(tuple(row) for row in y.tolist()),
                   _m=_clamped_cubic(t, y))
        self.sample(np.linspace(0.0, self.end_s, 200))     # raises ConfigError if out of reach

    @property
    def end_s(self) -> float:
        return self.times_s[-1]

    def _point(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p, p_dot, _ = _spline_sample(np.array(self.times_s), np.array(self.tip_m), self._m, t)
        return p, p_dot


@dataclass(frozen=True)
class TipCircle(_TaskSpaceReference):
    """The tip follows a circle (centre_m, radius_m, in the plane spanned by the unit vectors u and v)
    starting at rest at centre + radius u: the angle along the circle is a quintic blend from rest up
    to constant speed over `ramp_s`, then `laps` full turns of `period_s` each, then a blend back to
    rest. Joint references come from the closed-form inverse kinematics (elbow-up branch);
    velocities from J^-1 p_dot, accelerations by central differences of those (h = 1e-5 s)."""

    robot: object
    centre_m: tuple[float, float, float]
    radius_m: float
    u: tuple[float, float, float] = (1.0, 0.0, 0.0)
    v: tuple[float, float, float] = (0.0, 0.0, 1.0)
    period_s: float = 2.0
    laps: float = 2.0
    ramp_s: float = 0.5
    seed_q_rad: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        for name in ("radius_m", "period_s", "laps", "ramp_s"):
            checked(self, name, positive_float)
        for name in ("centre_m", "u", "v"):
            checked(self, name, tupled(vector), 3)
        self.sample(np.linspace(0.0, self.end_s, 200))     # raises ConfigError if out of reach

    @property
    def end_s(self) -> float:
        return 2.0 * self.ramp_s + self.laps * self.period_s

    def _angle(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Angle along the circle and its rate: the ramps are quintic blends of the speed."""
        w = 2.0 * np.pi / self.period_s
        r = self.ramp_s
        cruise = self.laps * self.period_s
        t = np.clip(t, 0.0, self.end_s)
        s_up, _, _ = _quintic(t / r)
        s_down, _, _ = _quintic((t - r - cruise) / r)
        rate = w * (s_up - s_down)
        # integral of the rate: quintic integrals in closed form
        def blend_integral(x):
            x = np.clip(x, 0.0, 1.0)
            return x ** 4 * (2.5 - 3.0 * x + x * x)
        up = w * r * blend_integral(t / r) + w * np.clip(t - r, 0.0, None)
        down = w * r * blend_integral((t - r - cruise) / r) + w * np.clip(t - 2 * r - cruise, 0.0, None)
        return up - down, rate

    def _point(self, t: np.ndarray):
        angle, rate = self._angle(t)
        u, v = np.array(self.u), np.array(self.v)
        direction = np.cos(angle)[:, None] * u + np.sin(angle)[:, None] * v
        tangent = -np.sin(angle)[:, None] * u + np.cos(angle)[:, None] * v
        p = np.array(self.centre_m) + self.radius_m * direction
        p_dot = self.radius_m * rate[:, None] * tangent
        return p, p_dot
