"""Fixed-step integration of the arm between control samples (torque held constant: zero-order hold)."""

from __future__ import annotations

import numpy as np

from .._jit import inline_kernel, kernel
from ..model import vecn as vn
from ..model.dynamics_kernels import ArmModel, accelerations, arm_model, forward_dynamics_kernel
from ..model.robot import RobotArrays


@inline_kernel
def _rk4(a: ArmModel, q, qd, tau, h: float):
    """One classical Runge-Kutta step of size h for x = (q, qd), xdot = (qd, FD(q, qd, tau)), on
    joint tuples (no allocation)."""
    k1q = qd
    k1v = accelerations(a, q, qd, tau)
    k2q = vn.axpy(qd, 0.5 * h, k1v)
    k2v = accelerations(a, vn.axpy(q, 0.5 * h, k1q), k2q, tau)
    k3q = vn.axpy(qd, 0.5 * h, k2v)
    k3v = accelerations(a, vn.axpy(q, 0.5 * h, k2q), k3q, tau)
    k4q = vn.axpy(qd, h, k3v)
    k4v = accelerations(a, vn.axpy(q, h, k3q), k4q, tau)
    q_next = vn.axpy(q, h / 6.0, vn.add(vn.axpy(k1q, 2.0, k2q), vn.axpy(k4q, 2.0, k3q)))
    qd_next = vn.axpy(qd, h / 6.0, vn.add(vn.axpy(k1v, 2.0, k2v), vn.axpy(k4v, 2.0, k3v)))
    return q_next, qd_next


@kernel
def _integrate(a: ArmModel, q, qd, tau, duration: float, substeps: int):
    """(q, qd) (tuples) after `duration` s under constant torque tau (tuple) with `substeps` RK4 steps."""
    h = duration / substeps
    for _ in range(substeps):
        q, qd = _rk4(a, q, qd, tau, h)
    return q, qd


def _integrate_held(a: RobotArrays, q, qd, tau, duration: float, substeps: int) -> tuple[np.ndarray, np.ndarray]:
    """(q, qd) (arrays (n,)) after `duration` s under constant torque tau (n,) with `substeps` RK4 steps."""
    q = vn.joint_tuple(q)
    q_next, qd_next = _integrate(arm_model(a, q), q, vn.joint_tuple(qd), vn.joint_tuple(tau), duration, substeps)
    return np.array(q_next), np.array(qd_next)


def state_derivative(a: RobotArrays, tau: np.ndarray):
    """xdot(t, x) for SciPy's solve_ivp, x = (q, qd) (2n,), under constant torque tau (n,)."""
    n = len(tau)
    tau = vn.joint_tuple(tau)

    def rhs(_t: float, x: np.ndarray) -> np.ndarray:
        return np.concatenate((x[n:], forward_dynamics_kernel(a, vn.joint_tuple(x[:n]), vn.joint_tuple(x[n:]), tau)))
    return rhs
