"""Fixed-step integration of the arm between control samples (torque held constant: zero-order hold)."""

from __future__ import annotations

import numpy as np

from ._jit import kernel
from .dynamics import _forward_dynamics
from .robot import RobotArrays


@kernel
def _rk4_step(a: RobotArrays, q, qd, tau, h: float):
    """One classical Runge-Kutta step of size h for x = (q, qd), xdot = (qd, FD(q, qd, tau))."""
    k1q = qd
    k1v = _forward_dynamics(a, q, qd, tau)
    k2q = qd + 0.5 * h * k1v
    k2v = _forward_dynamics(a, q + 0.5 * h * k1q, k2q, tau)
    k3q = qd + 0.5 * h * k2v
    k3v = _forward_dynamics(a, q + 0.5 * h * k2q, k3q, tau)
    k4q = qd + h * k3v
    k4v = _forward_dynamics(a, q + h * k3q, k4q, tau)
    q_next = q + (h / 6.0) * (k1q + 2.0 * k2q + 2.0 * k3q + k4q)
    qd_next = qd + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
    return q_next, qd_next


@kernel
def _integrate_held(a: RobotArrays, q, qd, tau, duration: float, substeps: int):
    """Advance (q, qd) by `duration` s under constant torque tau with `substeps` RK4 steps."""
    h = duration / substeps
    for _ in range(substeps):
        q, qd = _rk4_step(a, q, qd, tau, h)
    return q, qd


def state_derivative(a: RobotArrays, tau: np.ndarray):
    """xdot(t, x) for SciPy's solve_ivp, x = (q, qd) (6,), under constant torque tau (3,)."""
    def rhs(_t: float, x: np.ndarray) -> np.ndarray:
        return np.concatenate((x[3:], _forward_dynamics(a, x[:3], x[3:], tau)))
    return rhs
