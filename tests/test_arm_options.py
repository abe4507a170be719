"""The arm from the command line: --tip and --freeze beside --robot on every command that takes it, and
[robot] tip and freeze in a file; a gripper's fingers are held still by name, and the refusal that
asks for them says how."""

from __future__ import annotations

import json

import pytest
from _helpers import ARM3_URDF
from click.testing import CliRunner

import nnsmc
from nnsmc.cli import main
from nnsmc.studies.configuration import ExperimentConfig, build_robot

# the 3-joint test arm with a two-finger gripper on its tool link, the fingers coupled by <mimic>
GRIPPER = """  <joint name="finger_left" type="prismatic"><parent link="tool"/><child link="left"/>
    <origin xyz="0.05 0.02 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/></joint>
  <link name="left"><inertial><mass value="0.05"/>
    <inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="finger_right" type="prismatic"><parent link="tool"/><child link="right"/>
    <origin xyz="0.05 -0.02 0"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/>
    <mimic joint="finger_left"/></joint>
  <link name="right"><inertial><mass value="0.05"/>
    <inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>
"""
FREEZE = "finger_left=0.01,finger_right=0.01"
COMMANDS = {   # every command that takes --robot, with what makes it run short
    "reproduce": ["reproduce", "--controllers", "pd", "--duration", "6"],
    "compare": ["compare", "--controllers", "pd", "--duration", "2.5", "--n-changes", "0"],
    "tune": ["tune", "--controllers", "pd"],
    "bench": ["bench", "--controllers", "pd"],
    "rehearse": ["rehearse", "--controller", "pd"],
}


@pytest.fixture(scope="module")
def gripper_arm(tmp_path_factory):
    path = tmp_path_factory.mktemp("arm") / "gripper.urdf"
    path.write_text(ARM3_URDF.replace("INERTIAL_RPY", "0 0 0").replace("</robot>\n", GRIPPER))
    return path


def _one_error_line(result) -> str:
    assert result.exit_code == 2, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    return lines[0]


@pytest.mark.parametrize("command", COMMANDS)
def test_a_gripper_that_is_not_frozen_is_refused_saying_how_to_freeze_it(gripper_arm, tmp_path, command):
    result = CliRunner().invoke(main, [*COMMANDS[command], "--robot", str(gripper_arm), "--out", str(tmp_path / "o")])
    line = _one_error_line(result)
    assert "gripper.urdf" in line and "--freeze finger_" in line and "[robot]" in line
    assert not (tmp_path / "o").exists()


def test_frozen_fingers_and_a_tip_give_the_three_joint_arm(gripper_arm):
    arm = build_robot({"file": str(gripper_arm), "tip": "tool", "freeze": {"finger_left": 0.01, "finger_right": 0.01}})
    assert arm.joint_names == ("waist", "shoulder", "elbow")
    plain_file = gripper_arm.parent / "plain.urdf"
    plain_file.write_text(ARM3_URDF.replace("INERTIAL_RPY", "0 0 0"))
    plain = nnsmc.load_robot(plain_file, tip="tool")
    assert arm.tip_m == plain.tip_m
    assert sum(b.mass_kg for b in arm.links) == pytest.approx(sum(b.mass_kg for b in plain.links) + 0.1)


@pytest.mark.slow
def test_reproduce_runs_the_frozen_gripper_arm_short(gripper_arm, tmp_path):
    out = tmp_path / "o"
    result = CliRunner().invoke(main, [*COMMANDS["reproduce"], "--robot", str(gripper_arm), "--tip", "tool",
                                       "--freeze", FREEZE, "--out", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    robot = summary["controllers"]["pd"]["config"]["robot"]
    assert robot["tip"] == "tool" and robot["freeze"] == {"finger_left": 0.01, "finger_right": 0.01}
    phases = [p["label"] for p in summary["phases"]]
    assert phases == ["ptp", "load1"]      # --duration 6 s keeps the change at 5 s, drops those at 10-20 s


@pytest.mark.parametrize("args, changes", [(["--duration", "12"], [5.0, 10.0]), (["--duration", "2.5"], []),
                                           (["--n-changes", "1"], [5.0]), ([], [5.0, 10.0, 15.0, 20.0])])
def test_a_shorter_paper_drops_the_payload_changes_past_its_end(args, changes):
    from nnsmc.cli.options import _paper_table

    duration = float(args[1]) if args[:1] == ["--duration"] else None
    n_changes = int(args[1]) if args[:1] == ["--n-changes"] else None
    table = _paper_table(duration, n_changes)
    options = {k: v for k, v in table.items() if k != "name"}
    assert [c.time_s for c in nnsmc.scenario("paper", **options).payload_changes] == changes


def test_an_experiment_file_takes_tip_and_freeze_in_its_robot_table(gripper_arm, tmp_path):
    config = tmp_path / "exp.toml"
    config.write_text(f'controller = "pd"\n[robot]\nfile = "{gripper_arm}"\ntip = "tool"\n'
                      f'freeze = {{ finger_left = 0.01, finger_right = 0.01 }}\n')
    experiment = ExperimentConfig.from_toml(config)
    assert build_robot(experiment.robot).n_joints == 3
    config.write_text(f'controller = "pd"\n[robot]\nfile = "{gripper_arm}"\nfreeze = {{ finger_left = "open" }}\n')
    with pytest.raises(nnsmc.ConfigError, match="freeze in \\[robot\\] .* must be a table of finite numbers"):
        ExperimentConfig.from_toml(config)


@pytest.mark.parametrize("args, match", [
    (["reproduce", "--robot", "panda", "--tip", "hand"], "'panda' is a built-in arm"),
    (["compare", "--freeze", "joint1=0"], "'direct-drive' is a built-in arm"),
    (["reproduce", "--freeze", "finger_left"], "'finger_left' is not JOINT=VALUE"),
    (["reproduce", "--freeze", "finger_left=nan"], "is not JOINT=VALUE with a finite number"),
    (["run", "CONFIG", "--tip", "tool"], "--tip and --freeze apply to the arm of --robot FILE"),
    (["sweep", "CONFIG", "--freeze", "a=1"], "--tip and --freeze apply to the arm of --robot FILE"),
])
def test_tip_and_freeze_refusals_are_one_error_line(tmp_path, args, match):
    config = tmp_path / "exp.toml"
    config.write_text('controller = "pd"\n')
    result = CliRunner().invoke(main, [str(config) if a == "CONFIG" else a for a in args]
                                + ["--out", str(tmp_path / "o")])
    assert match in _one_error_line(result)
    assert not (tmp_path / "o").exists()


def test_the_rehearsals_controller_process_is_given_the_same_arm(gripper_arm):
    """rehearse passes --tip and --freeze on to the controller's own process, whose command line
    reads them back as the same values."""
    from nnsmc.realtime import controller_process, rehearsal

    config = rehearsal.RehearsalConfig(controller="pd", robot=str(gripper_arm), tip="tool",
                                       freeze={"finger_left": 0.01, "finger_right": 0.01})
    command = rehearsal.controller_command(config, "127.0.0.1:1", None)
    args = command[command.index("nnsmc.realtime.controller_process") + 1:]
    params = controller_process.main.make_context("controller_process", args).params
    assert (params["robot"], params["tip"], params["freeze"]) == (str(gripper_arm), "tool", config.freeze)


def test_payload_kg_overrides_the_sized_payload_and_is_named_given():
    from nnsmc.cli.options import _paper_table

    options = {k: v for k, v in _paper_table(None, None, 2.5).items() if k != "name"}
    scen = nnsmc.scenario("paper", nnsmc.builtin_robot("pelican"), **options)
    assert scen.payload_changes[0].payload.mass_kg == 2.5 and scen.payload_rule == "payload_kg given"
    result = CliRunner().invoke(main, ["reproduce", "--payload-kg", "0", "--out", "never"])
    assert "--payload-kg" in _one_error_line(result)
