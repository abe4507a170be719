"""Forward kinematics, the tip Jacobian and closed-form inverse kinematics of the PUMA-like arm.

Kernels (leading underscore) are plain functions over arrays; the public functions take a Robot,
validate their input and return NumPy float64 arrays. Frames and zero pose: see robot.py.
"""

from __future__ import annotations

import numpy as np

from ._validation import state_vector, vector
from .errors import ConfigError
from . import _vec3 as v3
from ._jit import kernel
from .robot import Robot


@kernel
def _link_step(rot, origin, joint_pos, joint_axis, angle):
    """Rotation and origin (tuples, base frame) of link i from those of link i - 1 (identity and zero
    for the base), the joint's position and axis in link i - 1 and its angle."""
    origin = v3.add(origin, v3.matvec(rot, v3.of(joint_pos)))
    rot = v3.matmul(rot, v3.axis_rotation(v3.of(joint_axis), angle))
    return rot, origin


@kernel
def _chain(joint_pos, joint_axis, q):
    """Rotations (r0, r1, r2) and origins (o0, o1, o2) of the three link frames in the base frame."""
    r0, o0 = _link_step(v3.IDENTITY, v3.ZERO, joint_pos[0], joint_axis[0], q[0])
    r1, o1 = _link_step(r0, o0, joint_pos[1], joint_axis[1], q[1])
    r2, o2 = _link_step(r1, o1, joint_pos[2], joint_axis[2], q[2])
    return (r0, r1, r2), (o0, o1, o2)


@kernel
def _tip_point(joint_pos, joint_axis, tip, q):
    """Tip position as a tuple."""
    rot, origin = _chain(joint_pos, joint_axis, q)
    return v3.add(origin[2], v3.matvec(rot[2], v3.of(tip)))


@kernel
def _tip_position(joint_pos, joint_axis, tip, q) -> np.ndarray:
    p = _tip_point(joint_pos, joint_axis, tip, q)
    return np.array([p[0], p[1], p[2]])


@kernel
def _tip_batch(joint_pos, joint_axis, tip, q) -> np.ndarray:
    """Tip positions (N, 3) of joint angles (N, 3); rows with a non-finite angle are NaN."""
    out = np.full((q.shape[0], 3), np.nan)
    for k in range(q.shape[0]):
        if np.isfinite(q[k, 0]) and np.isfinite(q[k, 1]) and np.isfinite(q[k, 2]):
            v3.store(out[k], _tip_point(joint_pos, joint_axis, tip, q[k]))
    return out


@kernel
def _tip_jacobian(joint_pos, joint_axis, tip, q) -> np.ndarray:
    """(3, 3) d(tip position)/dq: column i is (axis_i in base) x (tip - origin_i)."""
    rot, origin = _chain(joint_pos, joint_axis, q)
    p = v3.add(origin[2], v3.matvec(rot[2], v3.of(tip)))
    jac = np.empty((3, 3))
    for i in range(3):
        col = v3.cross(v3.matvec(rot[i], v3.of(joint_axis[i])), v3.sub(p, origin[i]))
        for r in range(3):
            jac[r, i] = col[r]
    return jac


def tip_position(robot: Robot, q: object) -> np.ndarray:
    """Tip position (3,) in metres in the base frame at joint angles q (3,) rad."""
    a = robot.arrays
    return _tip_position(a.joint_pos, a.joint_axis, a.tip, state_vector("q", q))


def tip_positions(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Tip positions (N, 3) in metres for a batch of joint angles (N, 3)."""
    a = robot.arrays
    return _tip_batch(a.joint_pos, a.joint_axis, a.tip, np.asarray(q, dtype=np.float64).reshape(-1, 3))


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
