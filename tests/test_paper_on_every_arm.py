"""Every built-in controller, with its default options for the arm (the tuned presets on the arms they
were tuned on, the default-gain rule elsewhere: docs/CONTROLLERS.md), completes the `paper` scenario
sized for that arm: on every built-in arm, on the 4-joint MJCF arm and the 3-joint URDF arm (a rotated
inertial, a fixed tool link as the tip) written by the tests."""

from __future__ import annotations

from pathlib import Path

import pytest

import nnsmc
from nnsmc.analysis import metrics

from _helpers import ARM3_URDF, ARM4_XML

BUILT_IN = ("pd", "ctc", "smc", "adaptive", "cnnsmc", "dnnsmc", "scnnsmc", "sdnnsmc")
FILES = {"arm4.xml": (ARM4_XML, None), "arm3.urdf": (ARM3_URDF.replace("INERTIAL_RPY", "0.3 -0.2 0.5"), "tool")}


@pytest.fixture(scope="module")
def arms(tmp_path_factory) -> dict[str, nnsmc.Robot]:
    folder: Path = tmp_path_factory.mktemp("arms")
    robots = {name: nnsmc.builtin_robot(name) for name in nnsmc.robot_names()}
    for file_name, (text, tip) in FILES.items():
        path = folder / file_name
        path.write_text(text)
        robots[file_name] = nnsmc.load_robot(path, tip=tip)
    return robots


def test_the_arms_are_every_built_in_one_and_both_files(arms):
    assert set(nnsmc.robot_names()) <= set(arms)
    assert [arms[name].n_joints for name in FILES] == [4, 3]


@pytest.mark.parametrize("arm", [*nnsmc.robot_names(), *FILES])
@pytest.mark.parametrize("name", BUILT_IN)
def test_every_controller_completes_paper_on_every_arm(arms, arm, name):
    robot = arms[arm]
    result = nnsmc.simulate(robot, nnsmc.make_controller(name, robot, 0), nnsmc.scenario("paper", robot=robot))
    assert result.meta["status"] == "completed", result.meta.get("message")
    summary = metrics.summary(result, robot.torque_limits_Nm)
    assert len(summary["load_peak_error_mm"]) == len(nnsmc.scenario("paper", robot=robot).payload_changes)
