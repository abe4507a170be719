"""Forward kinematics, the tip Jacobian and inverse kinematics of a serial arm of n joints.

Kernels (compiled by kernel or inline_kernel) are plain functions over the RobotArrays; those sim's
kernels call have public names (tip_point, tip_position_kernel), the rest a leading underscore. The
functions that take a Robot validate their input and return NumPy float64 arrays; tip_position and
tip_jacobian are one kernel each, called from Python as calls.py describes. Frames and zero
pose: see robot.py. Inverse kinematics is closed-form for the PUMA-like arms (those with a Geometry) and numerical
(damped least squares) for any other.
"""

from __future__ import annotations

import numpy as np

from .._jit import inline_kernel, kernel
from .._validation import state_vector, vector
from ..errors import ConfigError
from . import vec3 as v3
from .calls import admitted, call, inlined, jacobian, point
from .robot import Robot, RobotArrays, unpacked


@inline_kernel
def _link_step(rot, origin, joint_pos, joint_rot, rotated, joint_axis, prismatic, q_i):
    """Rotation and origin (tuples, base frame) of link i from those of link i - 1 (identity and zero
    for the base), joint i's placement (its RobotArrays entries) and value q_i (rad, or m for a
    prismatic joint)."""
    origin = v3.add(origin, v3.matvec(rot, joint_pos))
    if rotated > 0.0:
        rot = v3.matmul(rot, joint_rot)
    if prismatic > 0.0:
        return rot, v3.add(origin, v3.scale(v3.matvec(rot, joint_axis), q_i))
    return v3.matmul(rot, v3.axis_rotation(joint_axis, q_i)), origin


@inline_kernel
def _array_link_step(rot, origin, a: RobotArrays, i: int, q_i):
    """_link_step with joint i's placement read from the RobotArrays."""
    return _link_step(rot, origin, v3.row(a.joint_pos, i), v3.mat_at(a.joint_rot, i), a.rotated[i],
                      v3.row(a.joint_axis, i), a.prismatic[i], q_i)


@kernel
def tip_point(a: RobotArrays, q):
    """Tip position as a tuple."""
    rot = v3.IDENTITY
    origin = v3.ZERO
    for i in range(len(q)):
        rot, origin = _array_link_step(rot, origin, a, i, q[i])
    return v3.add(origin, v3.matvec(rot, v3.of(a.tip)))


@kernel
def tip_position_kernel(a: RobotArrays, q) -> np.ndarray:
    """tip_position compiled: the tip (3,) at q (tuple)."""
    p = tip_point(a, q)
    return np.array([p[0], p[1], p[2]])


@kernel
def _tip_batch(a: RobotArrays, q) -> np.ndarray:
    """Tip positions (N, 3) of joint values (N, n); rows with a non-finite value are NaN."""
    out = np.full((q.shape[0], 3), np.nan)
    for k in range(q.shape[0]):
        if np.all(np.isfinite(q[k])):
            v3.store(out[k], tip_point(a, q[k]))
    return out


@inline_kernel
def _jacobian_into(a: RobotArrays, q, jac) -> None:
    """d(tip position)/dq into jac (3, n): column i is z_i x (tip - o_i) for a revolute joint, z_i
    for a prismatic one (z_i its axis, o_i its origin, base frame)."""
    n = q.shape[0]
    z = np.empty((n, 3))
    origin = np.empty((n, 3))
    rot = v3.IDENTITY
    o = v3.ZERO
    for i in range(n):
        rot, o = _array_link_step(rot, o, a, i, q[i])
        v3.store_row(z, i, v3.matvec(rot, v3.row(a.joint_axis, i)))
        v3.store_row(origin, i, o)
    p = v3.add(o, v3.matvec(rot, v3.of(a.tip)))
    for i in range(n):
        col = v3.row(z, i) if a.prismatic[i] > 0.0 else v3.cross(v3.row(z, i), v3.sub(p, v3.row(origin, i)))
        for r in range(3):
            jac[r, i] = col[r]


@kernel
def _tip_jacobian(a: RobotArrays, q) -> np.ndarray:
    """The tip Jacobian (3, n) at q (n,)."""
    jac = np.empty((3, q.shape[0]))
    _jacobian_into(a, q, jac)
    return jac


_unpacked, _tip_point = inlined(unpacked), inlined(tip_point)


@call(("q",), point)
def _tip_position_call(packed, like, out, q) -> bool:
    """tip_position into out (3,)."""
    if not admitted(like, q):
        return False
    v3.store(out, _tip_point(_unpacked(packed), q))
    return True


@call(("q",), jacobian)
def _tip_jacobian_call(packed, like, out, q) -> bool:
    """tip_jacobian into out (3, n)."""
    if not admitted(like, q):
        return False
    _jacobian_into(_unpacked(packed), q, out)
    return True


def tip_position(robot: Robot, q: object) -> np.ndarray:
    """Tip position in the base frame: the forward kinematics of the tip point.

    Parameters
    ----------
    robot : Robot
        The arm.
    q : array_like, shape (n,)
        Joint values, rad (m for a prismatic joint).

    Returns
    -------
    ndarray, shape (3,)
        The tip's position in the base frame, m.

    Raises
    ------
    ConfigError
        If q is not n finite numbers.
    """
    return _tip_position_call(robot, q)


def tip_positions(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Tip positions (N, 3) in metres for a batch of joint values (N, n)."""
    return _tip_batch(robot.arrays, np.asarray(q, dtype=np.float64).reshape(-1, robot.n_joints))


def tip_jacobian(robot: Robot, q: object) -> np.ndarray:
    """Tip Jacobian J(q) in the base frame: tip velocity = J(q) @ qd.

    Parameters
    ----------
    robot : Robot
        The arm.
    q : array_like, shape (n,)
        Joint values, rad (m for a prismatic joint).

    Returns
    -------
    ndarray, shape (3, n)
        J(q), m/rad (a prismatic joint's column dimensionless, m/m).

    Raises
    ------
    ConfigError
        If q is not n finite numbers.
    """
    return _tip_jacobian_call(robot, q)


IK_TOLERANCE_M = 1e-10
IK_MAX_ITERATIONS = 200
IK_DAMPING_M = 1e-3
IK_LIMIT_MARGIN = 0.02      # numerical solutions keep this fraction of each joint's range from its limits


def inverse_kinematics(robot: Robot, p: object, *, q_start: object = None) -> np.ndarray:
    """Joint values that put the tip at a point of the base frame.

    A PUMA-like arm (robot.geometry) has a closed form (puma_inverse_kinematics: the arm reaching
    forward, elbow up). Any other arm, or any arm given q_start, is solved numerically by damped least
    squares, dq = J^T (J J^T + lambda^2 E)^-1 (p - tip(q)) with lambda = IK_DAMPING_M, each step kept
    inside the position limits less IK_LIMIT_MARGIN of each joint's range (a reference on a limit
    would stop the run), to IK_TOLERANCE_M: of a redundant arm's solutions, one near q_start.

    Parameters
    ----------
    robot : Robot
        The arm.
    p : array_like, shape (3,)
        The tip's target position in the base frame, m.
    q_start : array_like, shape (n,), optional
        Joint values the numerical solution starts from, rad (m for a prismatic joint); default the
        middle of the position limits (and the closed form where the arm has one).

    Returns
    -------
    ndarray, shape (n,)
        Joint values, rad (m for a prismatic joint), inside the position limits.

    Raises
    ------
    ConfigError
        If p is out of reach (within the joint limits), or p or q_start is not finite numbers of the
        right length.
    """
    p = vector("p", p, 3)
    if robot.geometry is not None and q_start is None:
        return puma_inverse_kinematics(robot, p)
    limits = robot.position_limits_rad
    margin = IK_LIMIT_MARGIN * (limits[:, 1] - limits[:, 0])
    low, high = limits[:, 0] + margin, limits[:, 1] - margin
    q = limits.mean(axis=1) if q_start is None else state_vector("q_start", q_start, robot.n_joints).copy()
    a = robot.arrays
    for _ in range(IK_MAX_ITERATIONS):
        error = p - tip_position_kernel(a, q)
        if np.linalg.norm(error) < IK_TOLERANCE_M:
            return q
        jac = _tip_jacobian(a, q)
        step = jac.T @ np.linalg.solve(jac @ jac.T + IK_DAMPING_M ** 2 * np.eye(3), error)
        q = np.clip(q + step, low, high)
    raise ConfigError(f"IK target {p.tolist()} is unreachable within the joint limits: the closest tip found "
                      f"is {np.linalg.norm(p - tip_position_kernel(a, q)) * 1e3:.3g} mm away")


def puma_inverse_kinematics(robot: Robot, p: np.ndarray) -> np.ndarray:
    """The closed form of a PUMA-like arm: joint angles (3,) rad that put the tip at p (3,) m.

    Branch: the arm reaches forward (the tip lies on the +x side of the shoulder in the waist frame)
    and the elbow is up: q3 >= atan2(a3, d4). Raises ConfigError if p is out of reach.
    """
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
