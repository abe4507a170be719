"""nnsmc.load_robot: MJCF and URDF files written here become Robots whose dynamics agree with MuJoCo's
and Pinocchio's, and every file the loader cannot represent is refused with the element named."""

from __future__ import annotations

import hashlib
import re
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest
from _helpers import ARM2_XML, ARM3_URDF, ARM4_URDF, ARM4_XML

import nnsmc
from nnsmc.errors import ConfigError, NnsmcWarning
from nnsmc.model.robots import load_robot
from nnsmc.model.verification import _mujoco_engine, _pinocchio_engine, verify_against_engines

ARM2_URDF = """<robot name="arm2u">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="50" velocity="3"/><dynamics damping="0.5" friction="0.2"/></joint>
  <link name="l1"><inertial><origin xyz="0.1 0 0" rpy="0.3 0 0"/><mass value="2"/>
    <inertia ixx="0.1" iyy="0.2" izz="0.25" ixy="0.01" ixz="0.0" iyz="0.02"/></inertial></link>
  <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0 0" rpy="0 0.5 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.2" upper="0.2" effort="80" velocity="1"/></joint>
  <link name="l2"><inertial><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="fix" type="fixed"><parent link="l2"/><child link="tool"/><origin xyz="0 0 0.2"/></joint>
  <link name="tool"><inertial><mass value="0.5"/>
    <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>
"""



def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture
def arm4_xml(tmp_path: Path) -> Path:
    return write(tmp_path, "arm4.xml", ARM4_XML)


@pytest.fixture
def arm4_urdf(tmp_path: Path) -> Path:
    return write(tmp_path, "arm4.urdf", ARM4_URDF)


def load_urdf4(path: Path, **kwargs) -> nnsmc.Robot:
    """The continuous joint a2 has no position limit: the documented default, announced."""
    with pytest.warns(NnsmcWarning, match=r"no position limit for joints \['a2'\]"):
        return load_robot(path, **kwargs)


def mujoco_tip(path: Path, values: dict[str, float], tip: str) -> np.ndarray:
    """The tip's position in the world by MuJoCo, with the named joints at `values`."""
    model = nnsmc.model.loading.compile_file(path)
    data = mujoco.MjData(model)
    for name, v in values.items():
        data.joint(name).qpos[0] = v
    mujoco.mj_forward(model, data)
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, tip) >= 0:
        return data.site(tip).xpos.copy()
    return data.body(tip).xpos.copy()


def states(robot: nnsmc.Robot, n: int = 3) -> np.ndarray:
    lim = robot.position_limits_rad
    return np.random.default_rng(7).uniform(lim[:, 0], lim[:, 1], (n, robot.n_joints))


# --- loaded robots agree with both engines -----------------------------------------------------------


@pytest.mark.parametrize("name, text, tip, freeze", [
    ("arm2.xml", ARM2_XML, None, None),
    ("arm2ref.xml", ARM2_XML.replace('armature="0.1"', 'armature="0.1" ref="0.3"').replace(
        'type="slide"', 'type="slide" ref="0.05"'), None, None),
    ("arm2.urdf", ARM2_URDF, "tool", None),
    ("arm3.urdf", ARM3_URDF.replace("INERTIAL_RPY", "0.3 -0.2 0.5"), "tool", None),
    ("arm4.xml", ARM4_XML, "tcp", None),
    ("arm4.xml", ARM4_XML, "tool", {"j2": 0.4}),
    ("arm4.urdf", ARM4_URDF, "tcp", None),
    ("arm4.urdf", ARM4_URDF, "tool", {"a3": 0.1}),
])
@pytest.mark.filterwarnings(r"ignore:arm4.urdf. no position limit for joints \['a2'\]")
@pytest.mark.filterwarnings("error")
def test_a_loaded_robot_has_the_files_dynamics_and_tip(tmp_path, name, text, tip, freeze):
    path = write(tmp_path, name, text)
    robot = load_robot(path, tip=tip, freeze=freeze, check=False)
    worst = verify_against_engines(robot, path, freeze=freeze)
    assert set(worst) == {f"{e} {qty}" for e in ("MuJoCo", "Pinocchio")
                          for qty in ("M(q)", "bias h+g", "gravity torque")}
    assert max(worst.values()) < 1e-10, worst
    for q in states(robot):
        reference = mujoco_tip(path, {**(freeze or {}), **dict(zip(robot.joint_names, q))}, tip or "tip")
        np.testing.assert_allclose(nnsmc.tip_position(robot, q), reference, atol=1e-12)


def test_the_check_runs_by_default_and_records_the_file(arm4_xml):
    robot = load_robot(arm4_xml)
    assert robot.name == "arm4"
    assert robot.source == hashlib.sha256(arm4_xml.read_bytes()).hexdigest()
    assert robot.n_joints == 4 and robot.joint_names == ("j1", "j2", "j3", "j4")


def test_the_3_joint_check_passes_with_a_rotated_inertial(tmp_path):
    path = write(tmp_path, "arm3.urdf", ARM3_URDF.replace("INERTIAL_RPY", "0.3 -0.2 0.5"))
    robot = load_robot(path, tip="tool")
    q = np.array([0.3, 0.5, -0.8])
    np.testing.assert_allclose(nnsmc.tip_position(robot, q),
                               mujoco_tip(path, dict(zip(robot.joint_names, q)), "tool"), atol=1e-12)


# --- the conventions ----------------------------------------------------------------------------------


def test_mjcf_limits_friction_and_rotor_follow_the_documented_conventions(arm4_xml):
    with pytest.warns(NnsmcWarning, match=r"no torque limit") as record:
        load_robot(write(arm4_xml.parent, "nolimit.xml", ARM4_XML.replace(
            ' actuatorfrcrange="-15 15"', "")), check=False)
    assert "['j4']" in str(record[0].message)
    with pytest.warns(NnsmcWarning, match=r"no speed limit for joints \['j1', 'j2', 'j3', 'j4'\]"):
        slow = load_robot(write(arm4_xml.parent, "nospeed.xml", ARM4_XML.split("<custom>")[0] + "</mujoco>"),
                          check=False)
    assert slow.speed_limits_rad_s.tolist() == [2 * np.pi, 2 * np.pi, 1.0, 2 * np.pi]   # rad/s, m/s
    robot = load_robot(arm4_xml, check=False)
    j1, j2, j3, j4 = robot.joints
    assert robot.torque_limits_Nm.tolist() == [100.0, 60.0, 200.0, 15.0]   # gear*ctrl, force, ctrl, actfrc
    assert robot.speed_limits_rad_s.tolist() == [3.0, 4.0, 0.5, 6.0]
    assert robot.position_limits_rad.tolist() == [[-2.5, 2.5], [-1.5, 1.5], [-0.1, 0.2], [-2.0, 2.0]]
    assert (j1.rotor_inertia_kgm2, j1.viscous_Nms, j1.coulomb_Nm) == (0.05, 0.4, 0.3)
    assert (j3.kind, j3.viscous_Nms, j4.coulomb_Nm) == ("prismatic", 3.0, 0.1)
    assert j2.axis == (0.6, 0.0, 0.8)
    # Link 2 is l2 with the counterweight merged in; link 4 is l4 with the tool.
    assert robot.links[1].mass_kg == pytest.approx(2.7) and robot.links[3].mass_kg == pytest.approx(1.2)


def test_urdf_limits_come_from_effort_and_velocity_and_missing_meshes_do_not_matter(arm4_urdf):
    robot = load_urdf4(arm4_urdf, check=False)
    assert robot.joint_names == ("a1", "a2", "a3", "a4")
    assert robot.torque_limits_Nm.tolist() == [120.0, 90.0, 300.0, 30.0]
    assert robot.speed_limits_rad_s.tolist() == [2.5, 3.0, 0.4, 5.0]
    assert robot.position_limits_rad[1].tolist() == list(nnsmc.model.loading.DEFAULT_POSITION_LIMITS["revolute"])
    assert (robot.joints[0].viscous_Nms, robot.joints[0].coulomb_Nm) == (0.5, 0.2)
    assert robot.joints[2].kind == "prismatic"
    # The default tip is the origin of the last body of the last link: the massless tcp link.
    assert np.allclose(robot.tip_m, load_urdf4(arm4_urdf, tip="tcp", check=False).tip_m)
    assert not np.allclose(robot.tip_m, load_urdf4(arm4_urdf, tip="tool", check=False).tip_m)


def test_a_frozen_joint_merges_its_link_into_the_parent(arm4_xml):
    robot = load_robot(arm4_xml, freeze={"j2": 0.4}, check=False)
    assert robot.joint_names == ("j1", "j3", "j4")
    assert robot.links[0].mass_kg == pytest.approx(3.0 + 2.0 + 0.7)


def test_a_builtin_name_gives_the_builtin_robot():
    assert load_robot("puma560") == nnsmc.builtin_robot("puma560")


MIMIC_URDF = ARM2_URDF.replace("""  <joint name="fix" type="fixed">""", """  <joint name="finger" type="prismatic">
    <parent link="l2"/><child link="f"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.2"/><mimic joint="j2"/></joint>
  <link name="f"><inertial><mass value="0.1"/>
    <inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="fix" type="fixed">""")


def test_a_urdf_mimic_is_refused_unless_the_coupled_joints_are_frozen(tmp_path):
    path = write(tmp_path, "mimic.urdf", MIMIC_URDF)
    with pytest.raises(ConfigError, match=r"equality constraint '\w+' couples joints \['finger', 'j2'\] "
                                          r"\(a URDF <mimic>\?\); freeze them"):
        load_robot(path)
    robot = load_robot(path, freeze={"finger": 0.01, "j2": 0.1}, tip="tool")
    assert robot.joint_names == ("j1",)


def test_a_body_on_several_frozen_joints_is_held_still_and_checked_against_mujoco_alone(tmp_path):
    carriage = ('<body name="carriage" pos="0.1 0 0"><joint name="x" type="slide" axis="1 0 0"/>'
                '<joint name="yaw" pos="0.05 0 0" axis="0 0 1"/>'
                '<inertial pos="0 0 0" mass="5" diaginertia="0.1 0.1 0.1"/>ARM</body>')
    arm = ARM2_XML.split("<worldbody>")[1].split("</worldbody>")[0]
    path = write(tmp_path, "carriage.xml", ARM2_XML.replace(arm, carriage.replace("ARM", arm)).replace(
        'data="3 1"', 'data="1 1 3 1"'))
    with pytest.raises(ConfigError, match=r"body 'carriage' has 2 joints \['x', 'yaw'\]; a link moves on one"):
        load_robot(path, freeze={"x": 0.3})
    with pytest.warns(NnsmcWarning, match=r"Pinocchio's model of carriage.xml has no 1-dof joints named \['x', "
                                          r"'yaw'\]: the loaded robot is checked against MuJoCo alone"):
        robot = load_robot(path, freeze={"x": 0.3, "yaw": 0.7})
    assert robot.joint_names == ("j1", "j2")
    q = np.array([0.2, 0.1])
    np.testing.assert_allclose(nnsmc.tip_position(robot, q),
                               mujoco_tip(path, {"x": 0.3, "yaw": 0.7, "j1": 0.2, "j2": 0.1}, "tip"), atol=1e-12)


# --- a real disagreement is caught ---------------------------------------------------------------------


def test_a_file_whose_inertial_is_rotated_otherwise_fails_the_check_naming_the_row(tmp_path):
    robot = load_robot(write(tmp_path, "arm3.urdf", ARM3_URDF.replace("INERTIAL_RPY", "0 0 0")), tip="tool")
    # Turned about x, the waist link's inertia about the waist axis (z) changes; about z it would not.
    other = write(tmp_path, "mis.urdf", ARM3_URDF.replace("INERTIAL_RPY", "0.4 0 0"))
    with pytest.raises(ConfigError, match=r"M\(q\) row '(waist|shoulder|elbow)' differs from MuJoCo's by "
                                          r"\S+ relative at q = "):
        verify_against_engines(robot, other)


def test_a_perturbed_link_inertia_fails_the_check_naming_the_joint(arm4_xml):
    robot = load_robot(arm4_xml, check=False)
    link = robot.links[3]
    bad = replace(robot, links=(*robot.links[:3], replace(link, inertia_kgm2=(
        *link.inertia_kgm2[:3], link.inertia_kgm2[3] + 2e-4, *link.inertia_kgm2[4:]))))
    with pytest.raises(ConfigError) as error:
        verify_against_engines(bad, arm4_xml)
    message = str(error.value)
    assert re.search(r"M\(q\) row 'j\d' differs from MuJoCo's by \S+ relative", message), message
    assert verify_against_engines(robot, arm4_xml)   # the unperturbed robot passes


@pytest.mark.filterwarnings(r"ignore:arm4.urdf. no position limit for joints \['a2'\]")
@pytest.mark.parametrize("name, text", [("arm4.xml", ARM4_XML), ("arm4.urdf", ARM4_URDF)])
def test_mujoco_and_pinocchio_agree_on_the_test_files(tmp_path, name, text):
    """The two references agree with each other (the loaded robot is only the list of joints here)."""
    path = write(tmp_path, name, text)
    robot = load_robot(path, check=False)
    model = nnsmc.model.loading.compile_file(path)
    mj = _mujoco_engine(model, robot.joint_names, {})
    pin = _pinocchio_engine(path, robot, {}, model.opt.gravity.copy())
    for q in states(robot):
        qd = np.linspace(-1.0, 1.0, 4)
        for ours, theirs in zip(mj(q, qd), pin(q, qd)):
            np.testing.assert_allclose(ours, theirs, rtol=1e-12, atol=1e-12)


# --- refusals -------------------------------------------------------------------------------------------

BODY = '<inertial pos="0 0 0.1" mass="1" diaginertia="0.01 0.01 0.01"/>'


def mjcf(inner: str, extra: str = "") -> str:
    return f"<mujoco><worldbody>{inner}</worldbody>{extra}</mujoco>"


@pytest.mark.parametrize("text, kwargs, pattern", [
    (mjcf(f'<body name="float"><freejoint name="fly"/>{BODY}</body>'), {},
     r"joint 'fly' of body 'float' is a free joint \(floating base\)"),
    (mjcf(f'<body name="b"><joint name="ball" type="ball"/>{BODY}</body>'), {}, r"joint 'ball' .* ball joint"),
    (mjcf(f'<body name="b2"><joint name="x"/><joint name="y" axis="1 0 0"/>{BODY}</body>'), {},
     r"body 'b2' has 2 joints"),
    (mjcf(f'<body name="trunk"><joint name="t"/>{BODY}<body name="left"><joint name="l"/>{BODY}</body>'
          f'<body name="right"><joint name="r"/>{BODY}</body></body>'), {},
     r"body 'trunk' carries two moving branches \(joints 'l' and 'r'\)"),
    (mjcf(f'<body name="a"><joint name="p"/>{BODY}<body name="b" pos="0 0 0.5"><joint name="q"/>{BODY}'
          '</body></body>', '<equality><connect name="loop" body1="b" body2="world" anchor="0 0 0"/></equality>'),
     {}, r"equality constraint 'loop' closes a loop"),
    (mjcf(f'<body name="still">{BODY}</body>'), {}, r"no hinge or slide joint"),
    (mjcf(f'<body name="a"><joint name="p"/><body name="ghost"><joint name="g"/></body>{BODY}</body>'), {},
     r"MuJoCo cannot read it: .*mass and inertia of moving bodies .* Element name 'ghost'"),
    (mjcf(f'<body name="a"><joint name="p"/>{BODY}</body>'), {"freeze": {"p": 0.0}},
     r"no hinge or slide joint left to control \(frozen: \['p'\]\)"),
    (mjcf(f'<body name="a"><joint name="p"/>{BODY}</body>'), {"freeze": {"nope": 0.0}},
     r"cannot freeze unknown joints \['nope'\]; joints: \['p'\]"),
    (mjcf(f'<body name="a"><joint name="p"/>{BODY}</body>'), {"freeze": {"p": "straight"}},
     r"freeze\['p'\] must be a number, got 'straight'"),
    (mjcf(f'<body name="a"><joint name="p"/>{BODY}<site name="s"/></body>'), {"tip": "hand"},
     r"tip 'hand' is no body, link or site; candidates on the last link: \['a', 's'\]"),
    (mjcf(f'<body name="a"><joint name="p"/>{BODY}<body name="b"><joint name="q"/>{BODY}</body></body>'),
     {"tip": "a"}, r"tip 'a' is not on the last link; candidates on the last link: \['b'\]"),
    (mjcf(f'<body name="a"><joint name="p"/>{BODY}</body>', '<actuator><motor joint="p" ctrlrange="0 10"/></actuator>'),
     {}, r"bad.xml: joint 'p': torque_limit_Nm must be > 0"),
    ("<mujoco><worldbody><body><joint type='spiral'/></body></worldbody></mujoco>", {},
     r"bad.xml: MuJoCo cannot read it: XML Error: invalid keyword: 'spiral'"),
    ("<mujoco><worldbody><body>", {}, r"bad.xml: MuJoCo cannot read it: "),
])
@pytest.mark.filterwarnings("error")
def test_a_file_the_loader_cannot_represent_is_refused_naming_the_element(tmp_path, text, kwargs, pattern):
    with pytest.raises(ConfigError, match=pattern) as error:
        load_robot(write(tmp_path, "bad.xml", text), **kwargs)
    assert "\n" not in str(error.value)


def test_a_missing_file_or_an_unknown_name_is_refused(tmp_path):
    with pytest.raises(ConfigError, match=r"robot file '.*nowhere.urdf' does not exist"):
        load_robot(tmp_path / "nowhere.urdf")
    with pytest.raises(ConfigError, match=r"unknown robot 'ur10'.*built-in arm "
                                          r"\['direct-drive', 'puma560', 'pelican', 'panda', 'ur5', 'fr3'\]"):
        load_robot("ur10")


def test_a_speed_numeric_of_the_wrong_length_is_refused(tmp_path):
    path = write(tmp_path, "arm2.xml", ARM2_XML.replace('data="3 1"', 'data="3 1 2"'))
    with pytest.raises(ConfigError, match=r"numeric 'speed_limit_rad_s' has 3 values; the file has 2 joints"):
        load_robot(path)
