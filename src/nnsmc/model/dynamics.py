"""Rigid-body dynamics of a Robot, Eq. (1): T = M(q) qdd + h(q, qd) + G_f(q) + F(qd), checked.

The functions that take a Robot validate shapes and return float64 arrays: torques in N m (N for a
prismatic joint), angles in rad. The computation is dynamics_kernels.py's (the recursive
Newton-Euler and composite-rigid-body algorithms, one code path for every n); each public function
is one kernel here, called from Python as calls.py describes (a float64 array of shape (n,) per
argument goes straight to its machine code; any other input is checked and converted first).
"""

from __future__ import annotations

import numpy as np

from .._jit import inline_kernel
from .._validation import state_vector
from . import vecn as vn
from .calls import admitted, call, inlined, per_joint, square, store
from .dynamics_kernels import (
    ArmModel,
    _friction_tuple,
    _potential_energy,
    _rnea_frames,
    accelerations,
    arm_model,
    inverse_dynamics_kernel,
    link_frames,
    mass_frames,
)
from .robot import Robot, unpacked

_unpacked, _arm_model, _accelerations = inlined(unpacked), inlined(arm_model), inlined(accelerations)


@inline_kernel
def _arm(packed, like) -> ArmModel:
    """The ArmModel of the packed arm (Robot.packed)."""
    return _arm_model(_unpacked(packed), like)


@call(("q",), square)
def _mass_matrix(packed, like, out, q) -> bool:
    """M(q) into out (n, n)."""
    if not admitted(like, q):
        return False
    arm, q = _arm(packed, like), vn.of(like, q)
    store(out, mass_frames(arm, link_frames(arm, q), q))
    return True


@call(("q", "qd"), per_joint)
def _bias_torque(packed, like, out, q, qd) -> bool:
    """h(q, qd) + G_f(q) into out (n,)."""
    if not (admitted(like, q) and admitted(like, qd)):
        return False
    arm, q = _arm(packed, like), vn.of(like, q)
    store(out, _rnea_frames(arm, link_frames(arm, q), vn.of(like, qd), vn.zeros_like(like), arm.gravity))
    return True


@call(("q",), per_joint)
def _gravity_torque(packed, like, out, q) -> bool:
    """G_f(q) into out (n,)."""
    if not admitted(like, q):
        return False
    arm, q = _arm(packed, like), vn.of(like, q)
    zero = vn.zeros_like(like)
    store(out, _rnea_frames(arm, link_frames(arm, q), zero, zero, arm.gravity))
    return True


@call(("qd",), per_joint)
def _friction_torque(packed, like, out, qd) -> bool:
    """F(qd) into out (n,)."""
    if not admitted(like, qd):
        return False
    store(out, _friction_tuple(_arm(packed, like), vn.of(like, qd)))
    return True


@call(("q", "qd", "qdd"), per_joint)
def _inverse_dynamics(packed, like, out, q, qd, qdd) -> bool:
    """T of Eq. (1) without disturbance into out (n,)."""
    if not (admitted(like, q) and admitted(like, qd) and admitted(like, qdd)):
        return False
    store(out, inverse_dynamics_kernel(_arm(packed, like), vn.of(like, q), vn.of(like, qd), vn.of(like, qdd)))
    return True


@call(("q", "qd", "tau"), per_joint)
def _forward_dynamics(packed, like, out, q, qd, tau) -> bool:
    """qdd under tau into out (n,)."""
    if not (admitted(like, q) and admitted(like, qd) and admitted(like, tau)):
        return False
    store(out, _accelerations(_arm(packed, like), vn.of(like, q), vn.of(like, qd), vn.of(like, tau)))
    return True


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
    return _mass_matrix(robot, q)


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
    return _bias_torque(robot, q, qd)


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
    return _gravity_torque(robot, q)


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
    return _friction_torque(robot, qd)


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
    return _inverse_dynamics(robot, q, qd, qdd)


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
    return _forward_dynamics(robot, q, qd, tau)


def kinetic_energy(robot: Robot, q: object, qd: object) -> float:
    """0.5 qd^T M(q) qd, J."""
    qd = state_vector("qd", qd, robot.n_joints)
    return float(0.5 * qd @ mass_matrix(robot, q) @ qd)


def potential_energy(robot: Robot, q: object) -> float:
    """Gravitational potential energy sum_i m_i g z_ci, J (zero at the base origin's height)."""
    return float(_potential_energy(robot.arrays, vn.joint_tuple(state_vector("q", q, robot.n_joints))))
