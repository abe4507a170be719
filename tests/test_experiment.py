"""Experiments from configuration files and the `reproduce` / `run` commands."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

import nnsmc
from nnsmc.cli import main
from nnsmc.studies.configuration import ExperimentConfig
from nnsmc.studies.running import run_experiments

SHORT = {"name": "paper", "n_changes": 1, "duration_s": 6.0}


def _invoke(args):
    return CliRunner().invoke(main, args, catch_exceptions=False)


@pytest.mark.parametrize("data, match", [
    ({"controller": "cnnsmc", "gains": {}}, r"unknown key\(s\) \['gains'\]"),
    ({"seed": 1}, "must name a controller"),
    ({"controller": "cnnsmc", "seed": -1}, "seed must be a non-negative integer"),
    ({"controller": "cnnsmc", "controller_options": {"kp": [1, 2]}},
     r"kp must have 3 elements \(one per joint of the arm\), got 2"),
    ({"controller": "cnnsmc", "controller_options": {"kv": [1, 0, 2]}}, "kv must be > 0"),
    ({"controller": "nope"}, "unknown controller 'nope'"),
    ({"controller": "cnnsmc", "scenario": {"name": "paper", "duraton_s": 3}}, r"unknown option\(s\) \['duraton_s'\]"),
    ({"controller": "cnnsmc", "scenario": {"name": "paper", "duration_s": 10}}, "must be longer than"),
    ({"controller": "cnnsmc", "plant": {"name": "bullet"}}, "unknown plant 'bullet'"),
    ({"controller": "cnnsmc", "sensor": {"mode": "perfect"}}, "sensor mode must be one of"),
    ({"controller": "cnnsmc", "robot": {"name": "ur10"}}, "unknown robot 'ur10'"),
    ({"controller": "cnnsmc", "robot": {"colour": "red"}}, r"unknown option\(s\) \['colour'\] in \[robot\]"),
    ({"controller": "cnnsmc", "robot": {"name": "panda", "file": "arm.urdf"}}, r"a built-in name or a file, not both"),
    ({"controller": "cnnsmc", "robot": "puma560"}, r"\[robot\] in configuration must be a table"),
])
def test_bad_configuration_is_rejected_before_any_run(tmp_path, data, match):
    with pytest.raises(nnsmc.ConfigError, match=match):
        run_experiments([ExperimentConfig.from_dict(data)], tmp_path / "out")
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_run_command_writes_every_output(tmp_path):
    config = tmp_path / "exp.toml"
    config.write_text('controller = "dnnsmc"\nseed = 2\n[scenario]\nname = "paper"\nn_changes = 1\n'
                      'duration_s = 6.0\n[sensor]\nnoise_counts = 0.5\n')
    out = tmp_path / "out"
    result = _invoke(["run", str(config), "--out", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    entry = summary["controllers"]["dnnsmc"]
    for key in ("ptp_peak_error_mm", "ptp_settling_time_s", "load_peak_error_mm", "load_settling_time_s",
                "steady_state_error_mm", "max_abs_torque_Nm", "step_time_us", "diverged"):
        assert key in entry
    assert len(entry["load_peak_error_mm"]) == 1 and len(entry["max_abs_torque_Nm"]) == 3
    assert entry["config"]["seed"] == 2 and entry["config"]["sensor"]["noise_counts"] == 0.5
    for name in ("summary.md", "dnnsmc.npz", "dnnsmc_tip_error.png", "dnnsmc_joints.png"):
        assert (out / name).is_file()
    loaded = nnsmc.Result.load(out / "dnnsmc.npz")
    assert loaded.meta["controller"]["seed"] == 2


def test_run_command_bad_file_exits_2_without_traceback(tmp_path):
    config = tmp_path / "bad.toml"
    config.write_text('controller = "cnnsmc"\n[controller_options]\nlearning_rate = 1e-6\n')
    result = _invoke(["run", str(config), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert result.output.startswith("error:") and "learning_rate" in result.output
    assert "Traceback" not in result.output
    missing = _invoke(["run", str(tmp_path / "missing.toml")])
    assert missing.exit_code == 2 and "no configuration file" in missing.output


def test_reproduce_rejects_unknown_controllers_and_short_durations(tmp_path):
    bad = _invoke(["reproduce", "--controllers", "cnnsmc,foo", "--out", str(tmp_path / "a")])
    assert bad.exit_code == 2 and "foo" in bad.output
    # a duration drops the payload changes after it (issue 25), but not the move, nor changes asked for
    for args in (["--duration", "0.5"], ["--duration", "3", "--n-changes", "1"]):
        short = _invoke(["reproduce", *args, "--out", str(tmp_path / "b")])
        assert short.exit_code == 2 and "must be longer than" in short.output, args
        assert "Traceback" not in short.output


@pytest.mark.slow
def test_a_diverging_run_is_marked_and_the_others_are_still_written(tmp_path):
    configs = [ExperimentConfig("cnnsmc", controller_options={"kv": 0.01}, scenario=SHORT),
               ExperimentConfig("pd", scenario=SHORT)]
    summary = run_experiments(configs, tmp_path)
    assert summary["controllers"]["cnnsmc"]["diverged"] is True
    assert summary["controllers"]["cnnsmc"]["message"]
    assert summary["controllers"]["pd"]["diverged"] is False
    written = json.loads((tmp_path / "summary.json").read_text())
    assert set(written["controllers"]) == {"cnnsmc", "pd"}
    assert "diverged" in (tmp_path / "summary.md").read_text()
    assert (tmp_path / "all_tip_error.png").is_file()


@pytest.mark.slow
def test_the_robot_table_selects_the_arm_everything_is_built_for(tmp_path):
    summary = run_experiments([ExperimentConfig.from_dict({"controller": "pd", "robot": {"name": "puma560"},
                                                           "scenario": SHORT})], tmp_path)
    assert summary["robot"] == "puma560"
    assert summary["controllers"]["pd"]["config"]["robot"] == {"name": "puma560"}
    puma = nnsmc.builtin_robot("puma560")
    expected = nnsmc.scenario("paper", robot=puma, **{k: v for k, v in SHORT.items() if k != "name"})
    loaded = nnsmc.Result.load(tmp_path / "pd.npz")
    puma_payload = expected.payload_changes[0].payload.mass_kg
    assert puma_payload != pytest.approx(nnsmc.scenario(
        "paper", robot=nnsmc.builtin_robot("direct-drive")).payload_changes[0].payload.mass_kg)
    assert loaded.payload_kg.max() == pytest.approx(puma_payload)     # the puma560's payload was simulated


@pytest.mark.slow
def test_the_paper_column_appears_for_the_paper_experiment_alone_and_phases_are_named(tmp_path):
    from nnsmc.studies.summaries import is_paper_experiment, summary_markdown

    assert is_paper_experiment({"name": "paper"})
    assert is_paper_experiment({"name": "paper", "duration_s": 25.0})
    assert not is_paper_experiment({"name": "paper", "duration_s": 21.0})
    assert not is_paper_experiment({"name": "circle"})
    short = run_experiments([ExperimentConfig("cnnsmc", scenario={"name": "paper", "duration_s": 21.0})],
                            tmp_path / "short")
    text = summary_markdown(short)
    assert "ptp 0-5 s, load1 5-10 s, load2 10-15 s, load3 15-20 s, load4 20-21 s" in text
    assert "left out" in text and "practically zero" not in text and " / " not in text
    paper_like = dict(short, paper_experiment=True)          # the same table for the paper's own run
    assert " / 4 |" in summary_markdown(paper_like)                 # CNNSMC's PTP peak, Section 2.2
    circle = dict(short, scenario="circle", paper_experiment=False)
    assert " / " not in summary_markdown(circle) and "not for `circle`" in summary_markdown(circle)


def test_experiments_naming_the_same_arm_and_scenario_share_them_and_an_edited_robot_file_is_read_again(tmp_path):
    from _helpers import ARM2_XML

    from nnsmc.studies.configuration import Prepared

    base = {"controller": "pd", "scenario": {"name": "ptp", "duration_s": 4.0}}
    first = Prepared(ExperimentConfig.from_dict(base))
    again = Prepared(ExperimentConfig.from_dict({**base, "controller": "cnnsmc", "seed": 3}))
    assert again.robot is first.robot and again.scenario is first.scenario
    assert again.controller is not first.controller                      # controllers hold state: never shared
    longer = Prepared(ExperimentConfig.from_dict({**base, "scenario": {"name": "ptp", "duration_s": 5.0}}))
    assert longer.scenario.duration_s == 5.0 and longer.robot is first.robot
    heavier = Prepared(ExperimentConfig.from_dict({**base, "plant": {"name": "analytic", "mass_scale": 1.5}}))
    assert heavier.robot is first.robot and heavier.plant_robot.links[0].mass_kg == 1.5 * first.robot.links[0].mass_kg

    path = tmp_path / "arm2.xml"
    path.write_text(ARM2_XML)
    on_file = {"controller": "pd", "robot": {"file": str(path)}, "scenario": {"name": "ptp", "duration_s": 4.0}}
    before = Prepared(ExperimentConfig.from_dict(on_file)).robot
    path.write_text(ARM2_XML.replace('mass="', 'mass="2', 1))             # the first body: 2 kg -> 22 kg
    after = Prepared(ExperimentConfig.from_dict(on_file)).robot
    assert after.source != before.source and after.links[0].mass_kg > before.links[0].mass_kg
