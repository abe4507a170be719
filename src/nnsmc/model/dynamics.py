"""Rigid-body dynamics of a Robot, Eq. (1): T = M(q) qdd + h(q, qd) + G_f(q) + F(qd), checked.

The functions that take a Robot validate shapes and return float64 arrays: torques in N m (N for a
prismatic joint), angles in rad. The computation is dynamics_kernels.py's (the recursive
Newton-Euler and composite-rigid-body algorithms, one code path for every n).
"""

from __future__ import annotations

import numpy as np

from .._validation import state_vector
from . import vecn as vn
from .dynamics_kernels import _friction, _mass_matrix, _potential_energy, forward_dynamics_kernel, rnea
from .robot import Robot


def _joint(robot: Robot, name: str, value: object) -> tuple[float, ...]:
    """A validated joint-space value as the kernels take it: a tuple of n floats."""
    return vn.joint_tuple(state_vector(name, value, robot.n_joints))


def mass_matrix(robot: Robot, q: object) -> np.ndarray:
    """Joint-space inertia matrix M(q) of Eq. (1), rotors included.

    Parameters
    ----------
    robot : Robot
        The arm (its current payload included).
    q : array_like, shape (n,)
        Joint values, rad (m for a prismatic joint).

    Returns
    -------
    ndarray, shape (n, n)
        M(q), kg m^2 (kg m or kg in a prismatic joint's row and column), symmetric positive definite.

    Raises
    ------
    ConfigError
        If a joint-space argument is not n finite numbers.
    """
    return _mass_matrix(robot.arrays, _joint(robot, "q", q))


def bias_torque(robot: Robot, q: object, qd: object) -> np.ndarray:
    """Bias torque h(q, qd) + G_f(q) of Eq. (1): Coriolis, centrifugal and gravity torque, no friction.

    Parameters
    ----------
    robot : Robot
        The arm (its current payload included).
    q : array_like, shape (n,)
        Joint values, rad (m for a prismatic joint).
    qd : array_like, shape (n,)
        Joint velocities, rad/s (m/s for a prismatic joint).

    Returns
    -------
    ndarray, shape (n,)
        h(q, qd) + G_f(q), N m (N for a prismatic joint).

    Raises
    ------
    ConfigError
        If a joint-space argument is not n finite numbers.
    """
    a = robot.arrays
    zero = (0.0,) * robot.n_joints
    return rnea(a, _joint(robot, "q", q), _joint(robot, "qd", qd), zero, a.gravity)


def gravity_torque(robot: Robot, q: object) -> np.ndarray:
    """Gravity torque G_f(q) of Eq. (1): the torque that holds the arm still against gravity at q.

    Parameters
    ----------
    robot : Robot
        The arm (its current payload included).
    q : array_like, shape (n,)
        Joint values, rad (m for a prismatic joint).

    Returns
    -------
    ndarray, shape (n,)
        G_f(q), N m (N for a prismatic joint).

    Raises
    ------
    ConfigError
        If a joint-space argument is not n finite numbers.
    """
    a = robot.arrays
    zero = (0.0,) * robot.n_joints
    return rnea(a, _joint(robot, "q", q), zero, zero, a.gravity)


def friction_torque(robot: Robot, qd: object) -> np.ndarray:
    """Friction torque F(qd) of Eq. (1): viscous plus smoothed Coulomb friction, opposing the motion.

    Parameters
    ----------
    robot : Robot
        The arm (its current payload included).
    qd : array_like, shape (n,)
        Joint velocities, rad/s (m/s for a prismatic joint).

    Returns
    -------
    ndarray, shape (n,)
        F(qd), N m (N for a prismatic joint); Joint gives its formula.

    Raises
    ------
    ConfigError
        If a joint-space argument is not n finite numbers.
    """
    return _friction(robot.arrays, _joint(robot, "qd", qd))


def inverse_dynamics(robot: Robot, q: object, qd: object, qdd: object) -> np.ndarray:
    """Joint torque T of Eq. (1) without disturbance: M(q) qdd + h(q, qd) + G_f(q) + F(qd).

    Parameters
    ----------
    robot : Robot
        The arm (its current payload included).
    q : array_like, shape (n,)
        Joint values, rad (m for a prismatic joint).
    qd : array_like, shape (n,)
        Joint velocities, rad/s (m/s for a prismatic joint).
    qdd : array_like, shape (n,)
        Joint accelerations, rad/s^2 (m/s^2 for a prismatic joint).

    Returns
    -------
    ndarray, shape (n,)
        T, N m (N for a prismatic joint).

    Raises
    ------
    ConfigError
        If a joint-space argument is not n finite numbers.
    """
    a = robot.arrays
    qd = _joint(robot, "qd", qd)
    return rnea(a, _joint(robot, "q", q), qd, _joint(robot, "qdd", qdd), a.gravity) + _friction(a, qd)


def forward_dynamics(robot: Robot, q: object, qd: object, tau: object) -> np.ndarray:
    """Joint accelerations produced by a torque: Eq. (1) solved for qdd (the inverse of inverse_dynamics).

    Parameters
    ----------
    robot : Robot
        The arm (its current payload included).
    q : array_like, shape (n,)
        Joint values, rad (m for a prismatic joint).
    qd : array_like, shape (n,)
        Joint velocities, rad/s (m/s for a prismatic joint).
    tau : array_like, shape (n,)
        Joint torques, N m (N for a prismatic joint).

    Returns
    -------
    ndarray, shape (n,)
        qdd, rad/s^2 (m/s^2 for a prismatic joint).

    Raises
    ------
    ConfigError
        If a joint-space argument is not n finite numbers.
    """
    return forward_dynamics_kernel(robot.arrays, _joint(robot, "q", q), _joint(robot, "qd", qd),
                             _joint(robot, "tau", tau))


def kinetic_energy(robot: Robot, q: object, qd: object) -> float:
    """0.5 qd^T M(q) qd, J."""
    qd = np.array(_joint(robot, "qd", qd))
    return float(0.5 * qd @ mass_matrix(robot, q) @ qd)


def potential_energy(robot: Robot, q: object) -> float:
    """Gravitational potential energy sum_i m_i g z_ci, J (zero at the base origin's height)."""
    return float(_potential_energy(robot.arrays, _joint(robot, "q", q)))
