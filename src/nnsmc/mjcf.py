"""The robot written as a MuJoCo MJCF model (an independent engine to cross-check the dynamics).

Bodies mirror robot.py: link frames parallel to the base at q = 0, one hinge per link, the rotor as
joint armature, viscous friction as joint damping, Coulomb friction as joint frictionloss (MuJoCo's
constraint-based dry friction, not this package's smooth tanh law: docs/MUJOCO.md), torque motors
limited to the motor torque. The payload is a separate body welded to the forearm at the tip (mass 0
when there is none), so that a plant can change it at run time.
"""

from __future__ import annotations

import numpy as np

from .robot import Robot


def _vec(values: np.ndarray) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.ravel(values))


def _full_inertia(inertia: np.ndarray) -> str:
    """MJCF fullinertia order: ixx iyy izz ixy ixz iyz."""
    return _vec([inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]])


def to_mjcf(robot: Robot, *, timestep_s: float = 0.0005, include_damping: bool = True,
            include_frictionloss: bool = True) -> str:
    """MJCF XML text of `robot`, including its current payload as the body named "payload"."""
    joint_pos = robot.arrays.joint_pos
    axes = robot.arrays.joint_axis
    names = ("waist", "shoulder", "elbow")
    payload = robot.payload
    p_inertia = np.array(payload.inertia_kgm2)
    body_xml = ""
    indent = "    "
    for i in reversed(range(3)):
        link = robot.links[i]
        joint = robot.joints[i]
        lo, hi = joint.position_limits_rad
        inner = body_xml
        if i == 2:
            inner = (f'{indent * 5}<site name="tip" pos="{_vec(robot.tip_offset_m)}" size="0.01"/>\n'
                     f'{indent * 5}<body name="payload" pos="{_vec(robot.tip_offset_m)}">\n'
                     f'{indent * 6}{_payload_inertial(payload.mass_kg, p_inertia)}\n'
                     f'{indent * 5}</body>\n')
        damping = joint.viscous_Nms if include_damping else 0.0
        frictionloss = joint.coulomb_Nm if include_frictionloss else 0.0
        body_xml = (
            f'{indent * (i + 2)}<body name="link{i + 1}" pos="{_vec(joint_pos[i])}">\n'
            f'{indent * (i + 3)}<joint name="{names[i]}" type="hinge" axis="{_vec(axes[i])}" '
            f'armature="{joint.rotor_inertia_kgm2:.17g}" damping="{damping:.17g}" '
            f'frictionloss="{frictionloss:.17g}" '
            f'range="{lo:.17g} {hi:.17g}" limited="false"/>\n'
            f'{indent * (i + 3)}<inertial pos="{_vec(link.com_m)}" mass="{link.mass_kg:.17g}" '
            f'fullinertia="{_full_inertia(link.inertia_matrix)}"/>\n'
            f'{indent * (i + 3)}<geom type="capsule" fromto="0 0 0 {_vec(_link_end(robot, i))}" '
            f'size="0.04" mass="0" contype="0" conaffinity="0"/>\n'
            f'{inner}'
            f'{indent * (i + 2)}</body>\n'
        )
    motors = "\n".join(
        f'{indent * 2}<motor name="{names[i]}_motor" joint="{names[i]}" gear="1" ctrllimited="true" '
        f'ctrlrange="{-j.torque_limit_Nm:.17g} {j.torque_limit_Nm:.17g}"/>'
        for i, j in enumerate(robot.joints))
    return (
        '<mujoco model="nnsmc_puma_like_dd_arm">\n'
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


def _link_end(robot: Robot, i: int) -> np.ndarray:
    """Where the drawn capsule of link i ends (visual only)."""
    if i == 2:
        return robot.tip_offset_m
    return robot.arrays.joint_pos[i + 1] + np.array([0.0, 0.0, 1e-3])
