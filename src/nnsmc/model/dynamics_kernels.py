"""The dynamics' kernels for a serial arm of n joints, Eq. (1): T = M(q) qdd + h(q, qd) + G_f(q) + F(qd).

One code path for every n. Torques by the recursive Newton-Euler algorithm in the base frame, the
mass matrix by the composite-rigid-body algorithm, both on one shared computation of the link
frames; the rotor inertia enters as an armature term (J_rotor qdd on its own joint). The payload is
part of link n (robot.py). Inside a kernel the joint-space values are tuples of length n (vecn:
compiled once per n, loops unrolled, no allocation) and each link's 3-vectors and 3x3 matrices are
tuples too (vec3); the constant model is the RobotArrays. Kernels (compiled by kernel or
inline_kernel) are plain functions; those the controllers' and sim's kernels call have public names
(arm_model, link_frames, mass_frames, solve_spd, inverse_dynamics_kernel, accelerations, rnea,
forward_dynamics_kernel), the rest a leading underscore (dynamics.py calls them). dynamics.py gives
them their checked face on a Robot.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._jit import inline_kernel, kernel
from . import vec3 as v3
from . import vecn as vn
from .kinematics import _link_step
from .robot import RobotArrays


class ArmModel(NamedTuple):
    """The RobotArrays as tuples, the form the dynamics kernels take (arm_model): each per-joint field a
    tuple over the n joints (of 3-tuples, or of 3x3 tuples), passed by value, read without memory
    indirection."""

    joint_pos: tuple
    joint_rot: tuple
    rotated: tuple
    joint_axis: tuple
    prismatic: tuple
    mass: tuple
    com: tuple
    inertia: tuple
    rotor: tuple
    viscous: tuple
    coulomb: tuple
    coulomb_eps: float
    gravity: tuple


@kernel
def arm_model(a: ArmModel, like) -> ArmModel:
    """The ArmModel of the RobotArrays `a`; `like` is a joint tuple (it gives the number of joints)."""
    return ArmModel(vn.rows(like, a.joint_pos), vn.matrices(like, a.joint_rot), vn.of(like, a.rotated),
                    vn.rows(like, a.joint_axis), vn.of(like, a.prismatic), vn.of(like, a.mass),
                    vn.rows(like, a.com), vn.matrices(like, a.inertia), vn.of(like, a.rotor),
                    vn.of(like, a.viscous), vn.of(like, a.coulomb), a.coulomb_eps, v3.of(a.gravity))


@inline_kernel
def link_frames(a: ArmModel, q):
    """(axes, origins, centres of mass, inertias about them) of the n links at q: each a tuple over
    the links of 3-vectors (3x3 matrices for the inertias), base frame."""
    vectors = vn.filled(q, v3.ZERO)
    z, origin, com = vectors, vectors, vectors
    inertia = vn.filled(q, v3.IDENTITY)
    rot = v3.IDENTITY
    o = v3.ZERO
    for i in range(len(q)):
        rot, o = _link_step(rot, o, a.joint_pos[i], a.joint_rot[i], a.rotated[i], a.joint_axis[i], a.prismatic[i],
                            q[i])
        z = vn.put(z, i, v3.matvec(rot, a.joint_axis[i]))
        origin = vn.put(origin, i, o)
        com = vn.put(com, i, v3.add(o, v3.matvec(rot, a.com[i])))
        inertia = vn.put(inertia, i, v3.matmul(v3.matmul(rot, a.inertia[i]), v3.transpose(rot)))
    return z, origin, com, inertia


@inline_kernel
def _rnea_frames(a: ArmModel, frames, qd, qdd, gravity):
    """Newton-Euler torques (tuple (n,): rigid arm, armature included, no friction) on precomputed
    frames; gravity enters as an upward acceleration of the base."""
    z, origin, com, inertia = frames
    n = len(qd)
    force = vn.filled(qd, v3.ZERO)
    moment = force
    omega = v3.ZERO
    alpha = v3.ZERO
    acc = v3.scale(gravity, -1.0)             # acceleration of the previous link's origin
    origin_prev = v3.ZERO
    for i in range(n):
        step = v3.sub(origin[i], origin_prev)
        acc = v3.add(acc, v3.add(v3.cross(alpha, step), v3.cross(omega, v3.cross(omega, step))))
        if a.prismatic[i] > 0.0:
            acc = v3.add(acc, v3.add(v3.scale(z[i], qdd[i]), v3.scale(v3.cross(omega, z[i]), 2.0 * qd[i])))
        else:
            alpha = v3.add(v3.add(alpha, v3.scale(z[i], qdd[i])), v3.cross(omega, v3.scale(z[i], qd[i])))
            omega = v3.add(omega, v3.scale(z[i], qd[i]))
        lever = v3.sub(com[i], origin[i])
        acc_com = v3.add(acc, v3.add(v3.cross(alpha, lever), v3.cross(omega, v3.cross(omega, lever))))
        force = vn.put(force, i, v3.scale(acc_com, a.mass[i]))
        moment = vn.put(moment, i, v3.add(v3.matvec(inertia[i], alpha),
                                          v3.cross(omega, v3.matvec(inertia[i], omega))))
        origin_prev = origin[i]
    tau = vn.zeros_like(qd)
    f_next = v3.ZERO
    n_next = v3.ZERO
    origin_next = v3.ZERO
    for k in range(n):
        i = n - 1 - k
        n_next = v3.add(v3.add(moment[i], n_next),
                        v3.add(v3.cross(v3.sub(com[i], origin[i]), force[i]),
                               v3.cross(v3.sub(origin_next, origin[i]), f_next)))
        f_next = v3.add(force[i], f_next)
        origin_next = origin[i]
        along = v3.dot(z[i], f_next) if a.prismatic[i] > 0.0 else v3.dot(z[i], n_next)
        tau = vn.put(tau, i, along + a.rotor[i] * qdd[i])
    return tau


@inline_kernel
def mass_frames(a: ArmModel, frames, q):
    """M(q) (a flat tuple of n x n entries, row-major) by the composite-rigid-body algorithm: the
    subtree of links j..n-1 (mass m, centre c, inertia I about c) driven by a unit acceleration of
    joint j at rest exerts the force F = m z_j x (c - o_j) and the moment I z_j about c (F = m z_j,
    no moment, for a prismatic joint); M_ij = z_i . (I z_j + (c - o_i) x F) for a revolute joint
    i <= j, z_i . F for a prismatic one."""
    z, origin, com, inertia = frames
    n = len(q)
    m = vn.squared(q)
    m_c = 0.0
    c_c = v3.ZERO
    i_c = inertia[n - 1]                       # replaced at j = n - 1 (typed here)
    for k in range(n):
        j = n - 1 - k
        m_j = a.mass[j]
        total = m_c + m_j
        c_new = v3.div(v3.add(v3.scale(c_c, m_c), v3.scale(com[j], m_j)), total)
        inertia_j = v3.shifted(inertia[j], m_j, v3.sub(com[j], c_new))
        i_c = inertia_j if k == 0 else v3.mat_add(v3.shifted(i_c, m_c, v3.sub(c_c, c_new)), inertia_j)
        m_c = total
        c_c = c_new
        if a.prismatic[j] > 0.0:
            force = v3.scale(z[j], m_c)
            moment = v3.ZERO
        else:
            force = v3.scale(v3.cross(z[j], v3.sub(c_c, origin[j])), m_c)
            moment = v3.matvec(i_c, z[j])
        for i in range(j + 1):
            if a.prismatic[i] > 0.0:
                m_ij = v3.dot(z[i], force)
            else:
                m_ij = v3.dot(z[i], v3.add(moment, v3.cross(v3.sub(c_c, origin[i]), force)))
            m = vn.put(m, i * n + j, m_ij)
            m = vn.put(m, j * n + i, m_ij)
        m = vn.put(m, j * n + j, m[j * n + j] + a.rotor[j])
    return m


@inline_kernel
def _joint_friction(a: ArmModel, j: int, qd_j) -> float:
    return a.viscous[j] * qd_j + a.coulomb[j] * np.tanh(qd_j / a.coulomb_eps)


@inline_kernel
def _friction_tuple(a: ArmModel, qd):
    """Viscous plus smoothed Coulomb friction (tuple (n,)), N m."""
    out = qd
    for j in range(len(qd)):
        out = vn.put(out, j, _joint_friction(a, j, qd[j]))
    return out


@inline_kernel
def solve_spd(m, b):
    """x (tuple) with m x = b for a symmetric positive definite m (flat, row-major), by Cholesky
    factorisation m = L L^T (L in the lower triangle of a flat tuple)."""
    n = len(b)
    low = m
    for j in range(n):
        d = m[j * n + j]
        for k in range(j):
            d -= low[j * n + k] * low[j * n + k]
        d = np.sqrt(d)
        low = vn.put(low, j * n + j, d)
        for i in range(j + 1, n):
            s = m[i * n + j]
            for k in range(j):
                s -= low[i * n + k] * low[j * n + k]
            low = vn.put(low, i * n + j, s / d)
    y = b
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= low[i * n + k] * y[k]
        y = vn.put(y, i, s / low[i * n + i])
    x = y
    for r in range(n):
        i = n - 1 - r
        s = y[i]
        for k in range(i + 1, n):
            s -= low[k * n + i] * x[k]
        x = vn.put(x, i, s / low[i * n + i])
    return x


@inline_kernel
def inverse_dynamics_kernel(a: ArmModel, q, qd, qdd):
    """T (tuple (n,)) of Eq. (1) without disturbance, M qdd + h + G_f + F, at (q, qd, qdd) (tuples)."""
    return vn.add(_rnea_frames(a, link_frames(a, q), qd, qdd, a.gravity), _friction_tuple(a, qd))


@kernel
def accelerations(a: ArmModel, q, qd, tau):
    """Forward dynamics: qdd (tuple (n,)) = M^-1 (tau - h - G_f - F) at (q, qd) under tau (tuples)."""
    frames = link_frames(a, q)
    bias = _rnea_frames(a, frames, qd, vn.zeros_like(qd), a.gravity)
    rhs = vn.sub(vn.sub(tau, bias), _friction_tuple(a, qd))
    return solve_spd(mass_frames(a, frames, q), rhs)


@kernel
def rnea(a: RobotArrays, q, qd, qdd, gravity) -> np.ndarray:
    """Joint torques (n,) of the rigid arm (no friction) for (q, qd, qdd) (tuples) under `gravity` (3,)."""
    arm = arm_model(a, q)
    return vn.to_array(_rnea_frames(arm, link_frames(arm, q), qd, qdd, v3.of(gravity)))


@kernel
def forward_dynamics_kernel(a: RobotArrays, q, qd, tau) -> np.ndarray:
    """forward_dynamics compiled: qdd (n,) at (q, qd) (tuples) under tau."""
    return vn.to_array(accelerations(arm_model(a, q), q, qd, tau))


@kernel
def _potential_energy(a: RobotArrays, q) -> float:
    arm = arm_model(a, q)
    _, _, com, _ = link_frames(arm, q)
    total = 0.0
    for i in range(len(q)):
        total -= arm.mass[i] * v3.dot(com[i], arm.gravity)
    return total
