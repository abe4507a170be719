"""Forward kinematics, the tip Jacobian and closed-form inverse kinematics of the PUMA-like arm.

Kernels (leading underscore) are plain functions over arrays; the public functions take a Robot,
validate their input and return NumPy float64 arrays. Frames and zero pose: see robot.py.
"""

from __future__ import annotations

import numpy as np

from ._validation import state_vector, vector
from .errors import ConfigError
from ._jit import kernel
from .robot import Robot


@kernel
def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors."""
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@kernel
def _matvec(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """m @ v for (3, 3) m and 3-vector v, without a BLAS call."""
    out = np.empty(3)
    for i in range(3):
        out[i] = m[i, 0] * v[0] + m[i, 1] * v[1] + m[i, 2] * v[2]
    return out


@kernel
def _matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a @ b for (3, 3) matrices, without a BLAS call."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]
    return out


@kernel
def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """(3, 3) rotation by `angle` rad about the unit vector `axis` (Rodrigues' formula)."""
    x, y, z = axis[0], axis[1], axis[2]
    c = np.cos(angle)
    s = np.sin(angle)
    v = 1.0 - c
    r = np.empty((3, 3))
    r[0, 0] = c + x * x * v
    r[0, 1] = x * y * v - z * s
    r[0, 2] = x * z * v + y * s
    r[1, 0] = y * x * v + z * s
    r[1, 1] = c + y * y * v
    r[1, 2] = y * z * v - x * s
    r[2, 0] = z * x * v - y * s
    r[2, 1] = z * y * v + x * s
    r[2, 2] = c + z * z * v
    return r


@kernel
def _link_frames(joint_pos: np.ndarray, joint_axis: np.ndarray, q: np.ndarray):
    """Rotations R (3, 3, 3) and origins o (3, 3) of the three link frames in the base frame."""
    rot = np.empty((3, 3, 3))
    origin = np.empty((3, 3))
    r_prev = np.eye(3)
    o_prev = np.zeros(3)
    for i in range(3):
        origin[i] = o_prev + _matvec(r_prev, joint_pos[i])
        rot[i] = _matmul(r_prev, _axis_rotation(joint_axis[i], q[i]))
        r_prev = rot[i]
        o_prev = origin[i]
    return rot, origin


@kernel
def _tip_position(joint_pos, joint_axis, tip, q) -> np.ndarray:
    rot, origin = _link_frames(joint_pos, joint_axis, q)
    return origin[2] + _matvec(rot[2], tip)


@kernel
def _tip_jacobian(joint_pos, joint_axis, tip, q) -> np.ndarray:
    """(3, 3) d(tip position)/dq: column i is (axis_i in base) x (tip - origin_i)."""
    rot, origin = _link_frames(joint_pos, joint_axis, q)
    p = origin[2] + _matvec(rot[2], tip)
    jac = np.empty((3, 3))
    for i in range(3):
        jac[:, i] = _cross(_matvec(rot[i], joint_axis[i]), p - origin[i])
    return jac


def tip_position(robot: Robot, q: object) -> np.ndarray:
    """Tip position (3,) in metres in the base frame at joint angles q (3,) rad."""
    a = robot.arrays
    return _tip_position(a.joint_pos, a.joint_axis, a.tip, state_vector("q", q))


def tip_positions(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Tip positions (N, 3) in metres for a batch of joint angles (N, 3)."""
    a = robot.arrays
    q = np.asarray(q, dtype=np.float64)
    return np.array([_tip_position(a.joint_pos, a.joint_axis, a.tip, qi) for qi in q]).reshape(-1, 3)


def tip_jacobian(robot: Robot, q: object) -> np.ndarray:
    """Tip Jacobian (3, 3), m/rad, in the base frame: tip velocity = J(q) @ qd."""
    a = robot.arrays
    return _tip_jacobian(a.joint_pos, a.joint_axis, a.tip, state_vector("q", q))


def inverse_kinematics(robot: Robot, p: object) -> np.ndarray:
    """Joint angles (3,) rad that put the tip at p (3,) m, base frame.

    Branch: the arm reaches forward (the tip lies on the +x side of the shoulder in the waist frame)
    and the elbow is up: q3 >= atan2(a3, d4). Raises ConfigError if p is out of reach.
    """
    p = vector("p", p, 3)
    g = robot.geometry
    d = g.shoulder_offset_m
    px, py, pz = p[0], p[1], p[2] - g.shoulder_height_m
    rho2 = px * px + py * py
    if rho2 < d * d:
        raise ConfigError(f"IK target {p.tolist()} is unreachable: closer than the shoulder offset "
                          f"{d} m to the waist axis")
    x_plane = np.sqrt(rho2 - d * d)
    q1 = np.arctan2(py, px) - np.arctan2(d, x_plane)
    a2 = g.upper_arm_m
    r = np.hypot(g.forearm_m, g.forearm_offset_m)
    phi = np.arctan2(g.forearm_offset_m, g.forearm_m)
    cos_beta = (x_plane ** 2 + pz ** 2 - a2 ** 2 - r ** 2) / (2.0 * a2 * r)
    if abs(cos_beta) > 1.0 + 1e-12:
        reach = (abs(a2 - r), a2 + r)
        raise ConfigError(f"IK target {p.tolist()} is unreachable: its distance from the shoulder must "
                          f"lie in [{reach[0]:.4f}, {reach[1]:.4f}] m")
    beta = -np.arccos(np.clip(cos_beta, -1.0, 1.0))
    q3 = phi - beta
    q2 = np.arctan2(pz, x_plane) - np.arctan2(r * np.sin(beta), a2 + r * np.cos(beta))
    q = np.array([q1, q2, q3])
    return (q + np.pi) % (2.0 * np.pi) - np.pi
