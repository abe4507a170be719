"""Robot files one mutation away from a valid serial chain (issue 24, classes 1, 6 and 8): a joint
removed, a second root, a branch, a link disconnected or missing, a joint of another type, a mass or
inertia that is not positive, a file that is not UTF-8, not XML or longer than a Robot holds. Each is
refused with one ConfigError naming the file, or loads as exactly the chain it describes (the moving
joints of the file, in order); either way no engine prints anything on the terminal."""

from __future__ import annotations

import copy
import subprocess
import sys
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator

import pytest

from nnsmc.errors import ConfigError, NnsmcWarning
from nnsmc.model.robots import load_robot

N = 3
INERTIA = {"ixx": "0.01", "iyy": "0.02", "izz": "0.02", "ixy": "0", "ixz": "0", "iyz": "0"}
URDF_MOVING = ("revolute", "continuous", "prismatic")
MJCF_MOVING = ("hinge", "slide")


def urdf_chain(n: int = N) -> ET.Element:
    """n revolute joints base to tip, then a tool link on a fixed joint."""
    robot = ET.Element("robot", name="chain")
    ET.SubElement(robot, "link", name="base")
    parent = "base"
    for i in range(1, n + 2):
        child = f"l{i}" if i <= n else "tool"
        joint = ET.SubElement(robot, "joint", name=f"j{i}" if i <= n else "flange",
                              type="revolute" if i <= n else "fixed")
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=child)
        ET.SubElement(joint, "origin", xyz="0 0 0.1" if i == 1 else "0.3 0 0")
        if i <= n:
            ET.SubElement(joint, "axis", xyz="0 0 1" if i % 3 == 1 else "0 1 0")
            ET.SubElement(joint, "limit", lower="-2", upper="2", effort="50", velocity="3")
        inertial = ET.SubElement(ET.SubElement(robot, "link", name=child), "inertial")
        ET.SubElement(inertial, "origin", xyz="0.15 0 0")
        ET.SubElement(inertial, "mass", value="2")
        ET.SubElement(inertial, "inertia", INERTIA)
        parent = child
    return robot


def mjcf_chain(n: int = N) -> ET.Element:
    """n hinge joints in nested bodies, then a tool body with the tip site."""
    mujoco = ET.Element("mujoco", model="chain")
    parent = ET.SubElement(mujoco, "worldbody")
    for i in range(1, n + 2):
        body = ET.SubElement(parent, "body", name=f"l{i}" if i <= n else "tool",
                             pos="0 0 0.1" if i == 1 else "0.3 0 0")
        if i <= n:
            ET.SubElement(body, "joint", name=f"j{i}", axis="0 0 1" if i % 3 == 1 else "0 1 0", range="-2 2")
        else:
            ET.SubElement(body, "site", name="tip")
        ET.SubElement(body, "inertial", pos="0.15 0 0", mass="2", diaginertia="0.01 0.02 0.02")
        parent = body
    return mujoco


def _urdf_link(robot: ET.Element, name: str) -> None:
    inertial = ET.SubElement(ET.SubElement(robot, "link", name=name), "inertial")
    ET.SubElement(inertial, "mass", value="1")
    ET.SubElement(inertial, "inertia", INERTIA)


def _urdf_joint(robot: ET.Element, name: str, kind: str, parent: str, child: str) -> None:
    joint = ET.SubElement(robot, "joint", name=name, type=kind)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    if kind != "fixed":
        ET.SubElement(joint, "limit", lower="-1", upper="1", effort="10", velocity="2")


def _mjcf_body(parent: ET.Element, name: str, joint: bool) -> ET.Element:
    body = ET.SubElement(parent, "body", name=name, pos="0.1 0 0")
    if joint:
        ET.SubElement(body, "joint", name=f"{name}_joint", axis="1 0 0")
    ET.SubElement(body, "inertial", pos="0 0 0", mass="1", diaginertia="0.01 0.01 0.01")
    return body


Mutation = Callable[[ET.Element], None]
REFUSE, EITHER = True, False        # the file describes no valid serial chain / it may describe one


def _urdf_mutations() -> Iterator[tuple[str, Mutation, bool]]:
    joints = [f"j{i}" for i in range(1, N + 1)] + ["flange"]
    links = [f"l{i}" for i in range(1, N + 1)] + ["tool"]

    def joint(root: ET.Element, name: str) -> ET.Element:
        return root.find(f"joint[@name='{name}']")

    def link(root: ET.Element, name: str) -> ET.Element:
        return root.find(f"link[@name='{name}']")

    for name in joints:
        yield f"drop-joint-{name}", lambda r, n=name: r.remove(joint(r, n)), REFUSE
        yield f"no-parent-element-{name}", lambda r, n=name: joint(r, n).remove(joint(r, n).find("parent")), REFUSE
        yield f"unknown-parent-{name}", lambda r, n=name: joint(r, n).find("parent").set("link", "nowhere"), REFUSE
        yield f"disconnect-child-of-{name}", lambda r, n=name: (
            joint(r, n).find("child").set("link", "orphan"), _urdf_link(r, "orphan")), REFUSE
    for name in joints[:-1]:
        yield f"no-limit-{name}", lambda r, n=name: joint(r, n).remove(joint(r, n).find("limit")), EITHER
        for kind in ("floating", "planar", "spherical", "screw"):
            yield f"type-{kind}-{name}", lambda r, n=name, k=kind: joint(r, n).set("type", k), REFUSE
        for kind in ("continuous", "prismatic", "fixed"):
            yield f"type-{kind}-{name}", lambda r, n=name, k=kind: joint(r, n).set("type", k), EITHER
    yield "second-root", lambda r: _urdf_link(r, "extra"), REFUSE
    for name in ["base", *links]:
        for kind in ("revolute", "fixed"):
            yield f"branch-{kind}-on-{name}", lambda r, n=name, k=kind: (
                _urdf_link(r, "side"), _urdf_joint(r, "side_joint", k, n, "side")), EITHER
    for name in links:
        yield f"drop-link-{name}", lambda r, n=name: r.remove(link(r, n)), REFUSE
        for value, verdict in (("0", EITHER), ("-1", REFUSE), ("nan", REFUSE), ("heavy", REFUSE)):
            yield f"mass-{value}-{name}", lambda r, n=name, v=value: (
                link(r, n).find("inertial/mass").set("value", v)), verdict
        for label, changes, verdict in (("negative", {"ixx": "-0.01"}, REFUSE), ("not-pd", {"ixy": "0.5"}, REFUSE),
                                        ("triangle", {"ixx": "0.5"}, REFUSE),
                                        ("zero", dict.fromkeys(("ixx", "iyy", "izz"), "0"), EITHER)):
            yield f"inertia-{label}-{name}", lambda r, n=name, c=changes: [
                link(r, n).find("inertial/inertia").set(k, v) for k, v in c.items()], verdict


def _mjcf_mutations() -> Iterator[tuple[str, Mutation, bool]]:
    bodies = [f"l{i}" for i in range(1, N + 1)] + ["tool"]

    def body(root: ET.Element, name: str) -> ET.Element:
        return root.find(f".//body[@name='{name}']")

    def disconnect(root: ET.Element, name: str) -> None:
        moved = body(root, name)
        root.find(f".//body[@name='{name}']/..").remove(moved)
        root.find("worldbody").append(moved)

    for name in bodies[:-1]:
        yield f"drop-joint-{name}", lambda r, n=name: body(r, n).remove(body(r, n).find("joint")), EITHER
        for kind, verdict in (("ball", REFUSE), ("free", REFUSE), ("spiral", REFUSE), ("slide", EITHER)):
            yield f"type-{kind}-{name}", lambda r, n=name, k=kind: body(r, n).find("joint").set("type", k), verdict
    yield "second-root", lambda r: _mjcf_body(r.find("worldbody"), "extra", joint=False), REFUSE
    yield "second-moving-root", lambda r: _mjcf_body(r.find("worldbody"), "extra", joint=True), REFUSE
    for name in bodies:
        yield f"disconnect-{name}", lambda r, n=name: disconnect(r, n), EITHER if name == "l1" else REFUSE
        for moving in (True, False):
            yield f"branch-{'moving' if moving else 'fixed'}-on-{name}", lambda r, n=name, m=moving: (
                _mjcf_body(body(r, n), "side", joint=m)), EITHER
        for value, verdict in (("0", EITHER), ("-1", REFUSE)):
            yield f"mass-{value}-{name}", lambda r, n=name, v=value: body(r, n).find("inertial").set("mass", v), verdict
        for label, values in (("negative", "-0.01 0.02 0.02"), ("triangle", "0.5 0.02 0.02")):
            yield f"inertia-{label}-{name}", lambda r, n=name, v=values: body(r, n).find("inertial").set(
                "diaginertia", v), REFUSE
        yield f"fullinertia-not-pd-{name}", lambda r, n=name: (
            body(r, n).find("inertial").attrib.pop("diaginertia"),
            body(r, n).find("inertial").set("fullinertia", "0.01 0.02 0.02 0.5 0 0")), REFUSE


def _cases() -> Iterator[tuple[str, str, bytes, bool]]:
    for suffix, chain, mutations in ((".urdf", urdf_chain, _urdf_mutations), (".xml", mjcf_chain, _mjcf_mutations)):
        for label, mutate, verdict in mutations():
            root = copy.deepcopy(chain())
            mutate(root)
            yield f"{suffix[1:]}-{label}", suffix, ET.tostring(root, encoding="unicode").encode(), verdict
        text = ET.tostring(chain(), encoding="unicode")
        yield (f"{suffix[1:]}-not-utf8", suffix, text.replace('name="l1"', 'name="l\xe91"').encode("latin-1"),
               REFUSE)
        yield f"{suffix[1:]}-truncated", suffix, text[:len(text) // 2].encode(), REFUSE
        yield f"{suffix[1:]}-40-joints", suffix, ET.tostring(chain(40), encoding="unicode").encode(), REFUSE


CASES = list(_cases())


def moving_joints(data: bytes, suffix: str) -> list[str]:
    """The file's own moving joints, in file order (the generated chains run base to tip in it)."""
    root = ET.fromstring(data)
    if suffix == ".urdf":
        return [j.get("name") for j in root.iter("joint") if j.get("type") in URDF_MOVING]
    return [j.get("name") for j in root.iter("joint") if j.get("type", "hinge") in MJCF_MOVING]


@pytest.mark.parametrize("suffix, chain", [(".urdf", urdf_chain), (".xml", mjcf_chain)])
def test_the_unmutated_chains_load_with_their_joints(tmp_path, suffix, chain):
    path = tmp_path / f"chain{suffix}"
    path.write_text(ET.tostring(chain(), encoding="unicode"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NnsmcWarning)        # the documented defaults (speed limits)
        assert load_robot(path).joint_names == tuple(f"j{i}" for i in range(1, N + 1))


@pytest.mark.parametrize("name, suffix, data, refuse", CASES, ids=[c[0] for c in CASES])
def test_a_mutated_file_is_refused_naming_it_or_loads_as_the_chain_it_describes(tmp_path, capfd, monkeypatch,
                                                                               name, suffix, data, refuse):
    monkeypatch.chdir(tmp_path)                 # where MuJoCo would write its MUJOCO_LOG.TXT
    path = tmp_path / f"{name}{suffix}"
    path.write_bytes(data)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NnsmcWarning)
            robot = load_robot(path)
    except ConfigError as error:
        message = str(error)
        assert path.name in message and "\n" not in message, message
    else:
        assert not refuse, f"{name} describes no valid serial chain but loaded"
        assert list(robot.joint_names) == moving_joints(data, suffix)
    assert capfd.readouterr() == ("", ""), "an engine printed on the terminal"
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name], "a file was written"


def _mutated_urdf(mutate: Mutation) -> str:
    root = urdf_chain()
    mutate(root)
    return ET.tostring(root, encoding="unicode")


# A missing joint (MuJoCo would weld the link to the world), one urdfdom refuses printing 2 lines
# (a revolute joint without <limit>), one MuJoCo refuses printing a warning (a NaN mass).
BROKEN = {
    "two_roots": _mutated_urdf(lambda r: r.remove(r.find("joint[@name='j2']"))),
    "no_limit": _mutated_urdf(lambda r: r.find("joint[@name='j2']").remove(r.find("joint[@name='j2']/limit"))),
    "nan_mass": _mutated_urdf(lambda r: r.find("link[@name='l2']/inertial/mass").set("value", "nan")),
}


@pytest.mark.parametrize("command", ["compare", "tune", "run"])
@pytest.mark.parametrize("broken", sorted(BROKEN))
@pytest.mark.slow
def test_a_command_refuses_a_broken_robot_file_in_one_line_and_writes_nothing(tmp_path, command, broken):
    (tmp_path / "exp.toml").write_text('controller = "pd"\n')
    (tmp_path / f"{broken}.urdf").write_text(BROKEN[broken])
    before = sorted(p.name for p in tmp_path.iterdir())
    args = {"compare": ["compare", "--controllers", "pd"], "tune": ["tune", "--controllers", "pd"],
            "run": ["run", "exp.toml"]}[command]
    done = subprocess.run([sys.executable, "-m", "nnsmc", *args, "--robot", f"{broken}.urdf"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and f"{broken}.urdf" in lines[0], done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == before, "a refused command wrote a file"
