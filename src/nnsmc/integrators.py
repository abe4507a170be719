"""Fixed-step integration of the arm between control samples (torque held constant: zero-order hold)."""

from __future__ import annotations

import numpy as np

from ._jit import kernel
from . import _vec3 as v3
from .dynamics import ArmModel, _accelerations, _forward_dynamics, _model
from .robot import RobotArrays


@kernel
def _rk4_tuples(arm: ArmModel, q, qd, tau, h: float):
    """One classical Runge-Kutta step of size h for x = (q, qd), xdot = (qd, FD(q, qd, tau)), on
    tuples (no allocation)."""
    k1q = qd
    k1v = _accelerations(arm, q, qd, tau)
    k2q = v3.add(qd, v3.scale(k1v, 0.5 * h))
    k2v = _accelerations(arm, v3.add(q, v3.scale(k1q, 0.5 * h)), k2q, tau)
    k3q = v3.add(qd, v3.scale(k2v, 0.5 * h))
    k3v = _accelerations(arm, v3.add(q, v3.scale(k2q, 0.5 * h)), k3q, tau)
    k4q = v3.add(qd, v3.scale(k3v, h))
    k4v = _accelerations(arm, v3.add(q, v3.scale(k3q, h)), k4q, tau)
    q_next = v3.add(q, v3.scale(v3.add(v3.add(k1q, v3.scale(k2q, 2.0)), v3.add(v3.scale(k3q, 2.0), k4q)), h / 6.0))
    qd_next = v3.add(qd, v3.scale(v3.add(v3.add(k1v, v3.scale(k2v, 2.0)), v3.add(v3.scale(k3v, 2.0), k4v)),
                                  h / 6.0))
    return q_next, qd_next


@kernel
def _integrate_tuples(arm: ArmModel, q, qd, tau, duration: float, substeps: int):
    """Advance (q, qd) (tuples) by `duration` s under constant torque tau with `substeps` RK4 steps."""
    h = duration / substeps
    for _ in range(substeps):
        q, qd = _rk4_tuples(arm, q, qd, tau, h)
    return q, qd


@kernel
def _integrate_held(a: RobotArrays, q, qd, tau, duration: float, substeps: int):
    """Advance (q, qd) (arrays (3,)) by `duration` s under constant torque tau with `substeps` RK4 steps."""
    q_next, qd_next = _integrate_tuples(_model(a), v3.of(q), v3.of(qd), v3.of(tau), duration, substeps)
    return v3.to_array(q_next), v3.to_array(qd_next)


def state_derivative(a: RobotArrays, tau: np.ndarray):
    """xdot(t, x) for SciPy's solve_ivp, x = (q, qd) (6,), under constant torque tau (3,)."""
    def rhs(_t: float, x: np.ndarray) -> np.ndarray:
        return np.concatenate((x[3:], _forward_dynamics(a, x[:3], x[3:], tau)))
    return rhs
