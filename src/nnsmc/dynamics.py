"""Rigid-body dynamics of the arm, Eq. (1): T = M(q) qdd + h(q, qd) + G_f(q) + F(qd).

Torques by the recursive Newton-Euler algorithm in the base frame, the mass matrix from the link
Jacobians, both on one shared computation of the link frames; the direct-drive rotor inertia enters
as an armature term (J_rotor qdd on its own joint). The payload is part of link 3 (robot.py).
Kernels (leading underscore) are plain functions over the RobotArrays; the public functions take a
Robot, validate shapes, and return float64 arrays: torques in N m, angles in rad.
"""

from __future__ import annotations

import numpy as np

from ._validation import state_vector
from ._jit import kernel
from . import _vec3 as v3
from .kinematics import _link_frames
from .robot import Robot, RobotArrays

_ZERO3 = np.zeros(3)


@kernel
def _frames(a: RobotArrays, q):
    """Per link, in the base frame: geo[0] joint axis, geo[1] joint origin, geo[2] centre of mass
    (each (3, 3), row = link), and the link inertia about its centre, inertia (3, 3, 3)."""
    geo = np.empty((3, 3, 3))
    inertia = np.empty((3, 3, 3))
    rot = v3.IDENTITY
    origin = v3.ZERO
    for i in range(3):
        origin = v3.add(origin, v3.matvec(rot, v3.of(a.joint_pos[i])))
        rot = v3.matmul(rot, v3.axis_rotation(v3.of(a.joint_axis[i]), q[i]))
        z = v3.matvec(rot, v3.of(a.joint_axis[i]))
        com = v3.add(origin, v3.matvec(rot, v3.of(a.com[i])))
        inertia_w = v3.matmul(v3.matmul(rot, v3.mat_of(a.inertia[i])), v3.transpose(rot))
        for r in range(3):
            geo[0, i, r] = z[r]
            geo[1, i, r] = origin[r]
            geo[2, i, r] = com[r]
            for c in range(3):
                inertia[i, r, c] = inertia_w[r][c]
    return geo, inertia


@kernel
def _rnea_frames(a: RobotArrays, geo, inertia, qd, qdd, gravity) -> np.ndarray:
    """Newton-Euler torques (3,) on precomputed frames: outward velocities and accelerations,
    inward forces and moments; gravity enters as an upward acceleration of the base."""
    force = np.empty((3, 3))
    moment = np.empty((3, 3))
    omega = v3.ZERO
    alpha = v3.ZERO
    acc = v3.scale(v3.of(gravity), -1.0)
    o_prev = v3.ZERO
    for i in range(3):
        z = v3.of(geo[0, i])
        origin = v3.of(geo[1, i])
        step = v3.sub(origin, o_prev)
        acc = v3.add(acc, v3.add(v3.cross(alpha, step), v3.cross(omega, v3.cross(omega, step))))
        alpha = v3.add(v3.add(alpha, v3.scale(z, qdd[i])), v3.cross(omega, v3.scale(z, qd[i])))
        omega = v3.add(omega, v3.scale(z, qd[i]))
        lever = v3.sub(v3.of(geo[2, i]), origin)
        acc_com = v3.add(acc, v3.add(v3.cross(alpha, lever), v3.cross(omega, v3.cross(omega, lever))))
        inertia_w = v3.mat_of(inertia[i])
        f = v3.scale(acc_com, a.mass[i])
        n = v3.add(v3.matvec(inertia_w, alpha), v3.cross(omega, v3.matvec(inertia_w, omega)))
        for r in range(3):
            force[i, r] = f[r]
            moment[i, r] = n[r]
        o_prev = origin
    tau = np.empty(3)
    f_next = v3.ZERO
    n_next = v3.ZERO
    for i in range(2, -1, -1):
        origin = v3.of(geo[1, i])
        to_next = v3.sub(v3.of(geo[1, i + 1]), origin) if i < 2 else v3.ZERO
        f = v3.of(force[i])
        n = v3.add(v3.add(v3.of(moment[i]), n_next),
                   v3.add(v3.cross(v3.sub(v3.of(geo[2, i]), origin), f), v3.cross(to_next, f_next)))
        f_next = v3.add(f, f_next)
        n_next = n
        tau[i] = v3.dot(v3.of(geo[0, i]), n) + a.rotor[i] * qdd[i]
    return tau


@kernel
def _mass_frames(a: RobotArrays, geo, inertia) -> np.ndarray:
    """M from the link Jacobians on precomputed frames: M_ij = sum_k m_k Jv_ki . Jv_kj + z_i . I_k z_j
    (k >= i, j), plus the rotor inertias on the diagonal; Jv_ki = z_i x (c_k - o_i)."""
    m = np.empty((3, 3))
    for i in range(3):
        z_i = v3.of(geo[0, i])
        o_i = v3.of(geo[1, i])
        for j in range(i, 3):
            z_j = v3.of(geo[0, j])
            o_j = v3.of(geo[1, j])
            total = 0.0
            for k in range(j, 3):
                c_k = v3.of(geo[2, k])
                jv_i = v3.cross(z_i, v3.sub(c_k, o_i))
                jv_j = v3.cross(z_j, v3.sub(c_k, o_j))
                total += a.mass[k] * v3.dot(jv_i, jv_j) + v3.dot(z_i, v3.matvec(v3.mat_of(inertia[k]), z_j))
            m[i, j] = total
            m[j, i] = total
        m[i, i] += a.rotor[i]
    return m


@kernel
def _rnea(a: RobotArrays, q, qd, qdd, gravity) -> np.ndarray:
    """Joint torques (3,) of the rigid arm (no friction) for (q, qd, qdd) under `gravity` (3,)."""
    geo, inertia = _frames(a, q)
    return _rnea_frames(a, geo, inertia, qd, qdd, gravity)


@kernel
def _mass_matrix(a: RobotArrays, q) -> np.ndarray:
    """M(q) (3, 3), rotors included."""
    geo, inertia = _frames(a, q)
    return _mass_frames(a, geo, inertia)


@kernel
def _friction(a: RobotArrays, qd) -> np.ndarray:
    """Viscous plus smoothed Coulomb friction (3,), N m."""
    out = np.empty(3)
    for j in range(3):
        out[j] = a.viscous[j] * qd[j] + a.coulomb[j] * np.tanh(qd[j] / a.coulomb_eps)
    return out


@kernel
def _forward_dynamics(a: RobotArrays, q, qd, tau) -> np.ndarray:
    geo, inertia = _frames(a, q)
    rhs = tau - _rnea_frames(a, geo, inertia, qd, np.zeros(3), a.gravity) - _friction(a, qd)
    return _solve_spd3(_mass_frames(a, geo, inertia), rhs)


@kernel
def _solve_spd3(m: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with m x = b for a symmetric positive definite (3, 3) m, by Cholesky factorisation."""
    l00 = np.sqrt(m[0, 0])
    l10 = m[1, 0] / l00
    l20 = m[2, 0] / l00
    l11 = np.sqrt(m[1, 1] - l10 * l10)
    l21 = (m[2, 1] - l20 * l10) / l11
    l22 = np.sqrt(m[2, 2] - l20 * l20 - l21 * l21)
    y0 = b[0] / l00
    y1 = (b[1] - l10 * y0) / l11
    y2 = (b[2] - l20 * y0 - l21 * y1) / l22
    x2 = y2 / l22
    x1 = (y1 - l21 * x2) / l11
    x0 = (y0 - l10 * x1 - l20 * x2) / l00
    x = np.empty(3)
    x[0] = x0
    x[1] = x1
    x[2] = x2
    return x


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
    rot, origin = _link_frames(a.joint_pos, a.joint_axis, state_vector("q", q))
    com_world = origin + np.einsum("ijk,ik->ij", rot, a.com)
    return float(-np.sum(a.mass * (com_world @ a.gravity)))
