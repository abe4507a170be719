"""Rigid-body dynamics of the arm, Eq. (1): T = M(q) qdd + h(q, qd) + G_f(q) + F(qd).

Torques by the recursive Newton-Euler algorithm in the base frame, the mass matrix from the link
Jacobians, both on one shared computation of the link frames; the direct-drive rotor inertia enters
as an armature term (J_rotor qdd on its own joint). The payload is part of link 3 (robot.py).
Kernels (leading underscore) are plain functions over the RobotArrays; the public functions take a
Robot, validate shapes, and return float64 arrays: torques in N m, angles in rad.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._validation import state_vector
from ._jit import kernel
from . import _vec3 as v3
from .kinematics import _link_step
from .robot import Robot, RobotArrays

_ZERO3 = np.zeros(3)


class ArmModel(NamedTuple):
    """The RobotArrays as tuples, the form the inner kernels take: tuples are passed by value, so a
    call costs no reference counting (arrays would cost two atomic operations each per call)."""

    joint_pos: tuple
    joint_axis: tuple
    mass: tuple
    com: tuple
    inertia: tuple
    rotor: tuple
    viscous: tuple
    coulomb: tuple
    coulomb_eps: float
    gravity: tuple


@kernel
def _model(a: RobotArrays) -> ArmModel:
    return ArmModel((v3.of(a.joint_pos[0]), v3.of(a.joint_pos[1]), v3.of(a.joint_pos[2])),
                    (v3.of(a.joint_axis[0]), v3.of(a.joint_axis[1]), v3.of(a.joint_axis[2])),
                    v3.of(a.mass), (v3.of(a.com[0]), v3.of(a.com[1]), v3.of(a.com[2])),
                    (v3.mat_of(a.inertia[0]), v3.mat_of(a.inertia[1]), v3.mat_of(a.inertia[2])),
                    v3.of(a.rotor), v3.of(a.viscous), v3.of(a.coulomb), a.coulomb_eps, v3.of(a.gravity))


@kernel
def _link_frame(rot, origin, arm: ArmModel, i: int, angle):
    """Link i's frame from link i - 1's: rotation, origin, joint axis z, centre of mass and inertia
    about the centre, all in the base frame (tuples)."""
    rot, origin = _link_step(rot, origin, arm.joint_pos[i], arm.joint_axis[i], angle)
    z = v3.matvec(rot, arm.joint_axis[i])
    com = v3.add(origin, v3.matvec(rot, arm.com[i]))
    inertia = v3.matmul(v3.matmul(rot, arm.inertia[i]), v3.transpose(rot))
    return rot, origin, z, com, inertia


@kernel
def _frames(arm: ArmModel, q):
    """(axes, origins, centres of mass, inertias): each a tuple over the three links, base frame."""
    r0, o0, z0, c0, i0 = _link_frame(v3.IDENTITY, v3.ZERO, arm, 0, q[0])
    r1, o1, z1, c1, i1 = _link_frame(r0, o0, arm, 1, q[1])
    _, o2, z2, c2, i2 = _link_frame(r1, o1, arm, 2, q[2])
    return (z0, z1, z2), (o0, o1, o2), (c0, c1, c2), (i0, i1, i2)


@kernel
def _outward(z, origin, origin_prev, com, inertia, mass, qd_i, qdd_i, omega, alpha, acc):
    """Newton-Euler outward step through one link: its angular velocity and acceleration and the
    acceleration of its origin, from its parent's, and the force and moment (about its centre of
    mass) that produce its motion."""
    step = v3.sub(origin, origin_prev)
    acc = v3.add(acc, v3.add(v3.cross(alpha, step), v3.cross(omega, v3.cross(omega, step))))
    alpha = v3.add(v3.add(alpha, v3.scale(z, qdd_i)), v3.cross(omega, v3.scale(z, qd_i)))
    omega = v3.add(omega, v3.scale(z, qd_i))
    lever = v3.sub(com, origin)
    acc_com = v3.add(acc, v3.add(v3.cross(alpha, lever), v3.cross(omega, v3.cross(omega, lever))))
    force = v3.scale(acc_com, mass)
    moment = v3.add(v3.matvec(inertia, alpha), v3.cross(omega, v3.matvec(inertia, omega)))
    return omega, alpha, acc, force, moment


@kernel
def _inward(force, moment, com, origin, origin_next, f_next, n_next):
    """Newton-Euler inward step: force and moment (about its origin) that the parent exerts on a
    link, from the link's own and those it exerts on its child."""
    n = v3.add(v3.add(moment, n_next),
               v3.add(v3.cross(v3.sub(com, origin), force), v3.cross(v3.sub(origin_next, origin), f_next)))
    return v3.add(force, f_next), n


@kernel
def _rnea_frames(arm: ArmModel, frames, qd, qdd, gravity):
    """Newton-Euler torques (tuple) on precomputed frames; gravity enters as an upward
    acceleration of the base."""
    z, o, c, inertia = frames
    up = v3.scale(v3.of(gravity), -1.0)
    w0, al0, ac0, f0, n0 = _outward(z[0], o[0], v3.ZERO, c[0], inertia[0], arm.mass[0], qd[0], qdd[0],
                                    v3.ZERO, v3.ZERO, up)
    w1, al1, ac1, f1, n1 = _outward(z[1], o[1], o[0], c[1], inertia[1], arm.mass[1], qd[1], qdd[1], w0, al0, ac0)
    _, _, _, f2, n2 = _outward(z[2], o[2], o[1], c[2], inertia[2], arm.mass[2], qd[2], qdd[2], w1, al1, ac1)
    f2t, n2t = _inward(f2, n2, c[2], o[2], v3.ZERO, v3.ZERO, v3.ZERO)
    f1t, n1t = _inward(f1, n1, c[1], o[1], o[2], f2t, n2t)
    _, n0t = _inward(f0, n0, c[0], o[0], o[1], f1t, n1t)
    return (v3.dot(z[0], n0t) + arm.rotor[0] * qdd[0], v3.dot(z[1], n1t) + arm.rotor[1] * qdd[1],
            v3.dot(z[2], n2t) + arm.rotor[2] * qdd[2])


@kernel
def _mass_entry(arm: ArmModel, frames, i: int, j: int) -> float:
    """M_ij (i <= j) from the link Jacobians: sum_k m_k Jv_ki . Jv_kj + z_i . I_k z_j over k >= j,
    with Jv_ki = z_i x (c_k - o_i); the rotor inertia on the diagonal."""
    z, o, c, inertia = frames
    total = 0.0
    for k in range(j, 3):
        jv_i = v3.cross(z[i], v3.sub(c[k], o[i]))
        jv_j = v3.cross(z[j], v3.sub(c[k], o[j]))
        total += arm.mass[k] * v3.dot(jv_i, jv_j) + v3.dot(z[i], v3.matvec(inertia[k], z[j]))
    return total + arm.rotor[i] if i == j else total


@kernel
def _mass_frames(arm: ArmModel, frames):
    """M (tuple of rows) on precomputed frames."""
    m00 = _mass_entry(arm, frames, 0, 0)
    m01 = _mass_entry(arm, frames, 0, 1)
    m02 = _mass_entry(arm, frames, 0, 2)
    m11 = _mass_entry(arm, frames, 1, 1)
    m12 = _mass_entry(arm, frames, 1, 2)
    m22 = _mass_entry(arm, frames, 2, 2)
    return (m00, m01, m02), (m01, m11, m12), (m02, m12, m22)


@kernel
def _joint_friction(arm: ArmModel, j: int, qd_j) -> float:
    return arm.viscous[j] * qd_j + arm.coulomb[j] * np.tanh(qd_j / arm.coulomb_eps)


@kernel
def _friction_tuple(arm: ArmModel, qd):
    """Viscous plus smoothed Coulomb friction (tuple), N m."""
    return (_joint_friction(arm, 0, qd[0]), _joint_friction(arm, 1, qd[1]), _joint_friction(arm, 2, qd[2]))


@kernel
def _solve_spd3(m, b):
    """x (tuple) with m x = b for a symmetric positive definite 3x3 m, by Cholesky factorisation."""
    l00 = np.sqrt(m[0][0])
    l10 = m[1][0] / l00
    l20 = m[2][0] / l00
    l11 = np.sqrt(m[1][1] - l10 * l10)
    l21 = (m[2][1] - l20 * l10) / l11
    l22 = np.sqrt(m[2][2] - l20 * l20 - l21 * l21)
    y0 = b[0] / l00
    y1 = (b[1] - l10 * y0) / l11
    y2 = (b[2] - l20 * y0 - l21 * y1) / l22
    x2 = y2 / l22
    x1 = (y1 - l21 * x2) / l11
    x0 = (y0 - l10 * x1 - l20 * x2) / l00
    return (x0, x1, x2)


@kernel
def _accelerations(arm: ArmModel, q, qd, tau):
    """Forward dynamics: qdd (tuple) = M^-1 (tau - h - G_f - F) for q, qd, tau (tuples or arrays)."""
    frames = _frames(arm, q)
    bias = _rnea_frames(arm, frames, qd, v3.ZERO, arm.gravity)
    rhs = v3.sub(v3.sub(tau, bias), _friction_tuple(arm, qd))
    return _solve_spd3(_mass_frames(arm, frames), rhs)


@kernel
def _rnea(a: RobotArrays, q, qd, qdd, gravity) -> np.ndarray:
    """Joint torques (3,) of the rigid arm (no friction) for (q, qd, qdd) under `gravity` (3,)."""
    arm = _model(a)
    return v3.to_array(_rnea_frames(arm, _frames(arm, q), qd, qdd, gravity))


@kernel
def _mass_matrix(a: RobotArrays, q) -> np.ndarray:
    """M(q) (3, 3), rotors included."""
    arm = _model(a)
    m = _mass_frames(arm, _frames(arm, q))
    out = np.empty((3, 3))
    for r in range(3):
        out[r] = v3.to_array(m[r])
    return out


@kernel
def _friction(a: RobotArrays, qd) -> np.ndarray:
    """Viscous plus smoothed Coulomb friction (3,), N m."""
    return v3.to_array(_friction_tuple(_model(a), qd))


@kernel
def _forward_dynamics(a: RobotArrays, q, qd, tau) -> np.ndarray:
    return v3.to_array(_accelerations(_model(a), q, qd, v3.of(tau)))


def mass_matrix(robot: Robot, q: object) -> np.ndarray:
    """Joint-space inertia matrix M(q) (3, 3), kg m^2, symmetric positive definite (rotors included)."""
    return _mass_matrix(robot.arrays, state_vector("q", q))


def bias_torque(robot: Robot, q: object, qd: object) -> np.ndarray:
    """h(q, qd) + G_f(q) (3,) N m: Coriolis, centrifugal and gravity torque, no friction."""
    a = robot.arrays
    return _rnea(a, state_vector("q", q), state_vector("qd", qd), _ZERO3, a.gravity)


def gravity_torque(robot: Robot, q: object) -> np.ndarray:
    """G_f(q) (3,) N m: the torque that holds the arm still against gravity at q."""
    a = robot.arrays
    return _rnea(a, state_vector("q", q), _ZERO3, _ZERO3, a.gravity)


def friction_torque(robot: Robot, qd: object) -> np.ndarray:
    """F(qd) (3,) N m: viscous plus smoothed Coulomb friction, opposing the motion."""
    return _friction(robot.arrays, state_vector("qd", qd))


def inverse_dynamics(robot: Robot, q: object, qd: object, qdd: object) -> np.ndarray:
    """T (3,) N m of Eq. (1) without disturbance: M qdd + h + G_f + F."""
    a = robot.arrays
    qd = state_vector("qd", qd)
    return _rnea(a, state_vector("q", q), qd, state_vector("qdd", qdd), a.gravity) + _friction(a, qd)


def forward_dynamics(robot: Robot, q: object, qd: object, tau: object) -> np.ndarray:
    """Joint accelerations qdd (3,) rad/s^2 produced by the torque tau (3,) N m (inverse of the above)."""
    return _forward_dynamics(robot.arrays, state_vector("q", q), state_vector("qd", qd),
                             state_vector("tau", tau))


def kinetic_energy(robot: Robot, q: object, qd: object) -> float:
    """0.5 qd^T M(q) qd, J."""
    qd = state_vector("qd", qd)
    return float(0.5 * qd @ mass_matrix(robot, q) @ qd)


def potential_energy(robot: Robot, q: object) -> float:
    """Gravitational potential energy sum_i m_i g z_ci, J (zero at the base origin's height)."""
    a = robot.arrays
    _, _, com, _ = _frames(_model(a), state_vector("q", q))
    return float(-np.sum(a.mass * (np.array(com) @ a.gravity)))
