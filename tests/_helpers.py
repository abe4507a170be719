"""Shared helpers and Hypothesis strategies of the test suite (the profile is set in conftest.py)."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

import nnsmc

ROBOT = nnsmc.default_robot()
# PD gains by the bandwidth design rule, the start of pd's tuning: tests of the loop and the plant that
# size their bounds by the PD stiffness use these, not the tuned defaults
DESIGN_PD = {"kp": (2500.0, 2500.0, 900.0), "kd": (120.0, 100.0, 30.0)}
Q_LIMITS = ROBOT.position_limits_rad
QD_LIMITS = ROBOT.speed_limits_rad_s


def _vec3(lows, highs):
    return st.tuples(*(st.floats(float(lo), float(hi), allow_nan=False, allow_infinity=False)
                       for lo, hi in zip(lows, highs))).map(np.array)


def joint_angles():
    """q inside the joint position limits."""
    return _vec3(Q_LIMITS[:, 0], Q_LIMITS[:, 1])


def joint_speeds():
    """qd inside +- the joint speed limits."""
    return _vec3(-QD_LIMITS, QD_LIMITS)


def joint_accelerations(limit: float = 200.0):
    return _vec3([-limit] * 3, [limit] * 3)


def rotation_from_quaternion(quat: np.ndarray) -> np.ndarray:
    w, x, y, z = quat / np.linalg.norm(quat)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


@st.composite
def box_inertias(draw, mass_kg: float):
    """A physical inertia (ixx, iyy, izz, ixy, ixz, iyz): a solid box of `mass_kg`, randomly rotated."""
    dims = np.array([draw(st.floats(0.02, 0.3)) for _ in range(3)])
    quat = np.array([draw(st.floats(-1.0, 1.0)) for _ in range(4)])
    if np.linalg.norm(quat) < 0.1:
        quat = np.array([1.0, 0.0, 0.0, 0.0])
    x, y, z = dims
    principal = mass_kg / 12.0 * np.diag([y * y + z * z, x * x + z * z, x * x + y * y])
    rot = rotation_from_quaternion(quat)
    i = rot @ principal @ rot.T
    # products below 1e-6 of the trace (an almost aligned box) are not resolved by MuJoCo's compiler
    # when two principal moments are equal (test_dynamics: the gyroscopic torque of a tiny product)
    i[np.abs(i) < 1e-6 * np.trace(i)] = 0.0
    return (i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2])


@st.composite
def payloads(draw, max_mass_kg: float = 15.0):
    """A tip payload of 0..max_mass_kg, sometimes with a random valid inertia (only when mass > 0)."""
    mass = draw(st.one_of(st.just(0.0), st.floats(0.0, max_mass_kg)))
    # MuJoCo rejects inertias below ~1e-15 kg m^2, so only payloads of some heft get one
    if mass >= 0.05 and draw(st.booleans()):
        return nnsmc.Payload(mass, draw(box_inertias(mass)))
    return nnsmc.Payload(mass)


def close_rel(actual, reference, rtol: float, atol_floor: float = 1e-12) -> bool:
    """||actual - reference|| <= rtol * ||reference|| + floor (norms over all elements)."""
    actual = np.asarray(actual)
    reference = np.asarray(reference)
    return bool(np.linalg.norm(actual - reference) <= rtol * np.linalg.norm(reference) + atol_floor)


def mujoco_model(robot: nnsmc.Robot, *, include_damping: bool = True):
    import mujoco

    model = mujoco.MjModel.from_xml_string(nnsmc.to_mjcf(robot, include_damping=include_damping))
    return model, mujoco.MjData(model)


def mujoco_forward(model, data, q, qd, ctrl=None) -> None:
    import mujoco

    data.qpos[:] = q
    data.qvel[:] = qd
    data.ctrl[:] = 0.0 if ctrl is None else ctrl
    mujoco.mj_forward(model, data)


def hold_scenario(q0=(0.3, 0.6, 1.2), duration_s: float = 1.0, **kwargs) -> nnsmc.Scenario:
    """Hold still at q0 (the arm starts there at rest)."""
    return nnsmc.Scenario(name="hold", duration_s=duration_s, trajectory=nnsmc.Trajectory(tuple(q0)),
                          **kwargs)


class Serial:
    """An executor (nnsmc.studies.sweeps.executors) that runs in this process, in reverse order (what uses it
    must not depend on the order); it counts the runs it executed."""

    description = "serial"

    def __init__(self) -> None:
        self.executed = 0

    def results(self, fn, base, runs):
        for run in reversed(runs):
            self.executed += 1
            yield fn(base, run)

    def close(self):
        pass


def learning_energy(ctrl, w_hidden, w_out, x, n0_p, n0_v, signal):
    """E(w) = 1/2 || s0 + G (N0 - N(w)) ||^2: Eq. (14) with Z frozen at its current value."""
    _, n_p, n_v = ctrl.estimate(*x, w_hidden=w_hidden, w_out=w_out)
    s = signal + ctrl.kp * (n0_p - n_p) + ctrl.kv * (n0_v - n_v)
    return 0.5 * float(s @ s)


def learning_gradient(ctrl, which, w_hidden0, w_out0, x, n0_p, n0_v, signal, h=1e-6):
    """Central finite differences of learning_energy over the output ("out") or hidden weights."""
    weights = w_out0 if which == "out" else w_hidden0
    grad = np.zeros_like(weights)
    for idx in np.ndindex(weights.shape):
        plus, minus = weights.copy(), weights.copy()
        plus[idx] += h
        minus[idx] -= h
        wp = (w_hidden0, plus) if which == "out" else (plus, w_out0)
        wm = (w_hidden0, minus) if which == "out" else (minus, w_out0)
        grad[idx] = (learning_energy(ctrl, *wp, x, n0_p, n0_v, signal)
                     - learning_energy(ctrl, *wm, x, n0_p, n0_v, signal)) / (2 * h)
    return grad


def _test_joint(axis, origin_m, torque_limit_Nm: float) -> nnsmc.Joint:
    return nnsmc.Joint(rotor_inertia_kgm2=0.0, viscous_Nms=0.1, coulomb_Nm=0.05, torque_limit_Nm=torque_limit_Nm,
                       speed_limit_rad_s=2.5, position_limits_rad=(-2.5, 2.5), origin_m=origin_m, axis=axis)


def planar_arm() -> nnsmc.Robot:
    """A 2-joint arm in the vertical x-z plane (both axes y), links 0.45 m, 6.5 and 2 kg."""
    joints = [_test_joint((0.0, 1.0, 0.0), (0.0, 0.0, 0.0), 150.0),
              _test_joint((0.0, 1.0, 0.0), (0.45, 0.0, 0.0), 60.0)]
    links = [nnsmc.RigidBody(6.5, (0.1, 0.0, 0.0), (0.01, 0.1, 0.1, 0.0, 0.0, 0.0)),
             nnsmc.RigidBody(2.0, (0.1, 0.0, 0.0), (0.005, 0.02, 0.02, 0.0, 0.0, 0.0))]
    return nnsmc.Robot(links=links, joints=joints, tip_m=(0.45, 0.0, 0.0), name="planar-2")


def seven_joint_chain() -> nnsmc.Robot:
    """A 7-joint chain standing up, axes alternating z and y (a Panda-like wrist: 87 and 12 N m motors)."""
    axes = [(0.0, 0.0, 1.0), (0.0, 1.0, 0.0)] * 3 + [(0.0, 0.0, 1.0)]
    limits = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
    joints = [_test_joint(axes[i], (0.0, 0.0, 0.3 if i else 0.1), limits[i]) for i in range(7)]
    links = [nnsmc.RigidBody(3.0 - 0.3 * i, (0.02, 0.01, 0.12), (0.03, 0.03, 0.01, 0.0, 0.0, 0.0)) for i in range(7)]
    return nnsmc.Robot(links=links, joints=joints, tip_m=(0.0, 0.0, 0.1), name="chain-7")


# A 4-joint MJCF arm: quat and euler placements, a joint pos off the body origin, an oblique axis, a
# slide, full and rotated inertias, a massive side body (a fixed branch merged into link 2), a
# massive tool body behind the last joint with a site, every limit convention (gear * ctrlrange,
# forcerange, actuatorfrcrange, none) and the speed-limit numeric.
ARM4_XML = """<mujoco model="arm4">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="base" pos="0 0 0.05">
      <body name="l1" pos="0 0 0.1" quat="0.96 0 0 0.28">
        <joint name="j1" axis="0 0 1" range="-2.5 2.5" armature="0.05" damping="0.4" frictionloss="0.3"/>
        <inertial pos="0.01 0.02 0.15" mass="3" fullinertia="0.05 0.06 0.02 0.001 -0.002 0.003"/>
        <body name="l2" pos="0.05 0 0.3" euler="1.2 0.1 -0.3">
          <joint name="j2" pos="0.02 0.01 0" axis="0.6 0 0.8" range="-1.5 1.5" armature="0.02" damping="0.2"/>
          <inertial pos="0.2 0 0.01" quat="0.9 0.1 0.2 0.3" mass="2" diaginertia="0.01 0.04 0.045"/>
          <body name="counterweight" pos="-0.1 0 0" euler="0.3 0 0">
            <inertial pos="0 0.01 0" mass="0.7" diaginertia="0.001 0.002 0.0025"/>
          </body>
          <body name="l3" pos="0.4 0 0" quat="0.7 0.7 0 0">
            <joint name="j3" type="slide" axis="1 0 0" range="-0.1 0.2" damping="3"/>
            <inertial pos="0.1 0 0" mass="1.2" fullinertia="0.002 0.01 0.011 0.0002 0 -0.0003"/>
            <body name="l4" pos="0.25 0.01 0" euler="0 0.4 0.2">
              <joint name="j4" pos="0 0 0.03" axis="0 1 0" range="-2 2" frictionloss="0.1" actuatorfrcrange="-15 15"/>
              <inertial pos="0.05 0 0" mass="0.8" fullinertia="0.001 0.002 0.0025 0 0.0001 0"/>
              <body name="tool" pos="0.1 0 0.02" quat="0.5 0.5 0.5 0.5">
                <inertial pos="0 0 0.03" mass="0.4" diaginertia="0.0004 0.0004 0.0002"/>
                <site name="tcp" pos="0 0 0.08"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="m1" joint="j1" gear="50" ctrlrange="-2 2"/>
    <motor joint="j2" ctrlrange="-80 80" forcerange="-60 60"/>
    <motor joint="j3" ctrlrange="-200 200"/>
  </actuator>
  <custom><numeric name="speed_limit_rad_s" data="3 4 0.5 6"/></custom>
</mujoco>
"""

# A 4-joint URDF arm: rpy origins, a continuous joint on an oblique axis, a prismatic joint, rotated
# inertials with products of inertia, missing mesh files, a massive tool link and a massless tcp link
# behind fixed joints.
ARM4_URDF = """<robot name="arm4u">
  <link name="base_link"/>
  <joint name="a1" type="revolute"><parent link="base_link"/><child link="u1"/>
    <origin xyz="0 0 0.2" rpy="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="120" velocity="2.5"/><dynamics damping="0.5" friction="0.2"/></joint>
  <link name="u1"><inertial><origin xyz="0 0.01 0.1" rpy="0.2 0.1 0"/><mass value="4"/>
    <inertia ixx="0.05" iyy="0.06" izz="0.03" ixy="0.002" ixz="-0.001" iyz="0.003"/></inertial>
    <visual><geometry><mesh filename="package://nowhere/u1.stl"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/u1_collision.stl"/></geometry></collision></link>
  <joint name="a2" type="continuous"><parent link="u1"/><child link="u2"/>
    <origin xyz="0.1 0 0.3" rpy="1.5708 0 0"/><axis xyz="0 0.6 0.8"/><limit effort="90" velocity="3"/></joint>
  <link name="u2"><inertial><origin xyz="0.2 0 0" rpy="0 0.3 0.1"/><mass value="2.5"/>
    <inertia ixx="0.01" iyy="0.05" izz="0.052" ixy="-0.001" ixz="0.002" iyz="0"/></inertial></link>
  <joint name="a3" type="prismatic"><parent link="u2"/><child link="u3"/>
    <origin xyz="0.4 0 0" rpy="0 0.5 0.2"/><axis xyz="1 0 0"/>
    <limit lower="-0.1" upper="0.3" effort="300" velocity="0.4"/></joint>
  <link name="u3"><inertial><origin xyz="0.05 0.01 0" rpy="0.1 0 0"/><mass value="1.1"/>
    <inertia ixx="0.002" iyy="0.008" izz="0.009" ixy="0.0001" ixz="0" iyz="0.0002"/></inertial></link>
  <joint name="a4" type="revolute"><parent link="u3"/><child link="u4"/>
    <origin xyz="0.2 0 0.05" rpy="-0.3 0.2 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="30" velocity="5"/></joint>
  <link name="u4"><inertial><origin xyz="0 0 0.04"/><mass value="0.6"/>
    <inertia ixx="0.001" iyy="0.0012" izz="0.0008" ixy="0" ixz="0.0001" iyz="0"/></inertial></link>
  <joint name="flange" type="fixed"><parent link="u4"/><child link="tool"/>
    <origin xyz="0 0 0.1" rpy="0 1.5708 0"/></joint>
  <link name="tool"><inertial><origin xyz="0.02 0 0" rpy="0 0 0.4"/><mass value="0.5"/>
    <inertia ixx="0.0005" iyy="0.0006" izz="0.0007" ixy="0.00005" ixz="0" iyz="0"/></inertial></link>
  <joint name="tcp_joint" type="fixed"><parent link="tool"/><child link="tcp"/><origin xyz="0 0 0.05"/></joint>
  <link name="tcp"/>
</robot>
"""

ARM2_XML = """<mujoco model="arm2">
  <worldbody>
    <body name="l1" pos="0 0 0.1" euler="0.1 0.2 0.3">
      <joint name="j1" axis="0 0.6 0.8" pos="0.05 0 0" armature="0.1" damping="0.3" range="-1 1"/>
      <inertial pos="0.1 0.02 0" mass="2" fullinertia="0.1 0.2 0.25 0.01 0.0 0.02"/>
      <body name="l2" pos="0.3 0 0" quat="0.9 0.1 0.3 0.2">
        <joint name="j2" type="slide" axis="1 0 0" range="-0.2 0.2"/>
        <inertial pos="0 0.1 0" mass="1" diaginertia="0.01 0.02 0.015"/>
        <site name="tip" pos="0 0 0.2"/>
      </body>
    </body>
  </worldbody>
  <actuator><motor joint="j1" gear="2" ctrlrange="-10 10"/><motor joint="j2" ctrlrange="-40 40"/></actuator>
  <custom><numeric name="speed_limit_rad_s" data="3 1"/></custom>
</mujoco>
"""

# Three revolute joints with every link frame parallel to the base at q = 0 (the shape the 3-joint
# kernels take), a rotated inertial and a fixed tool link.
ARM3_URDF = """<robot name="arm3">
  <link name="base"/>
  <joint name="waist" type="revolute"><parent link="base"/><child link="a"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="100" velocity="3"/><dynamics damping="1"/></joint>
  <link name="a"><inertial><origin xyz="0 0 0.2" rpy="INERTIAL_RPY"/><mass value="5"/>
    <inertia ixx="0.1" iyy="0.12" izz="0.05" ixy="0.01" ixz="0" iyz="0.005"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 0.4"/>
    <axis xyz="0 -1 0"/><limit lower="-1.5" upper="2" effort="80" velocity="3"/></joint>
  <link name="b"><inertial><origin xyz="0.2 0.05 0" rpy="0 0 0.3"/><mass value="3"/>
    <inertia ixx="0.01" iyy="0.05" izz="0.05" ixy="0.001" ixz="0.002" iyz="0"/></inertial></link>
  <joint name="elbow" type="revolute"><parent link="b"/><child link="c"/><origin xyz="0.4 0.1 0"/>
    <axis xyz="0 1 0"/><limit lower="-2.5" upper="2.5" effort="40" velocity="4"/></joint>
  <link name="c"><inertial><origin xyz="0.15 0 0"/><mass value="1.5"/>
    <inertia ixx="0.002" iyy="0.02" izz="0.02" ixy="0" ixz="0.001" iyz="0"/></inertial></link>
  <joint name="flange" type="fixed"><parent link="c"/><child link="tool"/><origin xyz="0.35 0 0.02"/></joint>
  <link name="tool"><inertial><origin xyz="0.02 0 0"/><mass value="0.4"/>
    <inertia ixx="0.0004" iyy="0.0003" izz="0.0003" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>
"""


# `paper` on every arm: every built-in controller on every built-in arm and on two arms from files
# written here (the 4-joint MJCF and the 3-joint URDF with a rotated inertial and a fixed tool link as
# its tip). tests/test_paper_on_every_arm.py runs them, and docs/regenerate.py writes the table of
# docs/CONTROLLERS.md from the same runs; both take the set from here.
EVERY_ARM_CONTROLLERS = ("pd", "ctc", "smc", "adaptive", "cnnsmc", "dnnsmc", "scnnsmc", "sdnnsmc")
# the runs whose defaults leave the arm (docs/CONTROLLERS.md: the Panda's reference passes a coupling
# its diagonal misses, kappa = 13-32); every other run completes
EVERY_ARM_LEAVES = {("panda", "dnnsmc")}
EVERY_ARM_FILES = {"arm4.xml": (ARM4_XML, None),                   # file name: (text, tip)
                   "arm3.urdf": (ARM3_URDF.replace("INERTIAL_RPY", "0.3 -0.2 0.5"), "tool")}


def every_arm(folder) -> dict[str, nnsmc.Robot]:
    """The arms of `paper` on every arm by name: the built-in ones, then EVERY_ARM_FILES written into
    `folder` and loaded."""
    from pathlib import Path

    robots = {name: nnsmc.builtin_robot(name) for name in nnsmc.robot_names()}
    for file_name, (text, tip) in EVERY_ARM_FILES.items():
        path = Path(folder) / file_name
        path.write_text(text)
        robots[file_name] = nnsmc.load_robot(path, tip=tip)
    return robots
