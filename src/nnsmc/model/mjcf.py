"""The robot written as a MuJoCo MJCF model (an independent engine to cross-check the dynamics).

Bodies mirror robot.py: one body per link, placed by its joint's origin and rotation, one hinge (or
slide) joint per body, the rotor as joint armature, viscous friction as joint damping, Coulomb friction
as joint frictionloss (MuJoCo's constraint-based dry friction, not this package's smooth tanh law: docs/MUJOCO.md),
torque motors limited to the motor torque. The payload is a separate body welded to the last link at the tip (mass 0
when there is none), so that a plant can change it at run time.
"""

from __future__ import annotations

import mujoco
import numpy as np

from .. import _engine_output  # noqa: F401 - MuJoCo's warnings (a run going unstable) write no MUJOCO_LOG.TXT
from .robot import PRISMATIC, Robot


def _vec(values: np.ndarray) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.ravel(values))


def _full_inertia(inertia: np.ndarray) -> str:
    """MJCF fullinertia order: ixx iyy izz ixy ixz iyz."""
    return _vec([inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]])


def _quat(rotation: np.ndarray) -> str:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation, dtype=np.float64).ravel())
    return _vec(quat)


def to_mjcf(robot: Robot, *, timestep_s: float = 0.0005, include_damping: bool = True,
            include_frictionloss: bool = True) -> str:
    """MJCF XML text of a robot, including its current payload as the body named "payload".

    Each link a body with its joint (hinge or slide, with its armature) and inertial, a site "tip" at
    the tip point, one motor per joint with the torque limits as its control range, and gravity
    along -z; MuJoCo's RK4 integrator.

    Parameters
    ----------
    robot : Robot
        The arm.
    timestep_s : float, default 0.0005
        The model's integration time step, s.
    include_damping : bool, default True
        Write each joint's viscous_Nms as its damping (else 0).
    include_frictionloss : bool, default True
        Write each joint's coulomb_Nm as its frictionloss (else 0).

    Returns
    -------
    str
        The MJCF document.
    """
    names = robot.joint_names
    payload = robot.payload
    p_inertia = np.array(payload.inertia_kgm2)
    n = robot.n_joints
    tip = np.array(robot.tip_m)
    body_xml = ""
    indent = "    "
    for i in reversed(range(n)):
        link = robot.links[i]
        joint = robot.joints[i]
        lo, hi = joint.position_limits_rad
        inner = body_xml
        if i == n - 1:
            inner = (f'{indent * (n + 2)}<site name="tip" pos="{_vec(tip)}" size="0.01"/>\n'
                     f'{indent * (n + 2)}<body name="payload" pos="{_vec(tip)}">\n'
                     f'{indent * (n + 3)}{_payload_inertial(payload.mass_kg, p_inertia)}\n'
                     f'{indent * (n + 2)}</body>\n')
        end = tip if i == n - 1 else np.array(robot.joints[i + 1].origin_m)
        damping = joint.viscous_Nms if include_damping else 0.0
        frictionloss = joint.coulomb_Nm if include_frictionloss else 0.0
        kind = "slide" if joint.kind == PRISMATIC else "hinge"
        body_xml = (
            f'{indent * (i + 2)}<body name="link{i + 1}" pos="{_vec(joint.origin_m)}" '
            f'quat="{_quat(joint.rotation_matrix)}">\n'
            f'{indent * (i + 3)}<joint name="{names[i]}" type="{kind}" axis="{_vec(joint.axis)}" '
            f'armature="{joint.rotor_inertia_kgm2:.17g}" damping="{damping:.17g}" '
            f'frictionloss="{frictionloss:.17g}" '
            f'range="{lo:.17g} {hi:.17g}" limited="false"/>\n'
            f'{indent * (i + 3)}<inertial pos="{_vec(link.com_m)}" mass="{link.mass_kg:.17g}" '
            f'fullinertia="{_full_inertia(link.inertia_matrix)}"/>\n'
            f'{indent * (i + 3)}<geom type="capsule" fromto="0 0 0 {_vec(end + np.array([0.0, 0.0, 1e-3]))}" '
            f'size="0.04" mass="0" contype="0" conaffinity="0"/>\n'
            f'{inner}'
            f'{indent * (i + 2)}</body>\n'
        )
    motors = "\n".join(
        f'{indent * 2}<motor name="{names[i]}_motor" joint="{names[i]}" gear="1" ctrllimited="true" '
        f'ctrlrange="{-j.torque_limit_Nm:.17g} {j.torque_limit_Nm:.17g}"/>'
        for i, j in enumerate(robot.joints))
    return (
        f'<mujoco model="nnsmc_{robot.name}">\n'
        f'{indent}<compiler angle="radian" autolimits="true"/>\n'
        f'{indent}<option timestep="{timestep_s:.17g}" gravity="0 0 {-robot.gravity_m_s2:.17g}" '
        'integrator="RK4"/>\n'
        f'{indent}<worldbody>\n{body_xml}{indent}</worldbody>\n'
        f'{indent}<actuator>\n{motors}\n{indent}</actuator>\n'
        '</mujoco>\n'
    )


def _payload_inertial(mass_kg: float, inertia: np.ndarray) -> str:
    """The payload's <inertial>: diagonal zeros are allowed by MuJoCo, a full tensor must be definite."""
    if np.any(inertia[3:] != 0.0):
        return f'<inertial pos="0 0 0" mass="{mass_kg:.17g}" fullinertia="{_vec(inertia)}"/>'
    return f'<inertial pos="0 0 0" mass="{mass_kg:.17g}" diaginertia="{_vec(inertia[:3])}"/>'
