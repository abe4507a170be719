"""`nnsmc bench --anchors`: the anchor sections run within bench (a stage each) into its report and JSON,
the sections that need the [bench] extra are skipped without it (or refused when named), and a baseline
file that cannot serve is one error line before any measurement starts."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

import nnsmc
from nnsmc.cli import main
from nnsmc.errors import ConfigError
from nnsmc.studies import bench
from nnsmc.studies.anchors import run
from nnsmc.studies.anchors.report import ratios, read_baseline

COMMITTED = Path(__file__).resolve().parents[1] / "benchmarks" / "anchors.json"
ROW = {"arm": "direct-drive", "call": "mass_matrix / crba", "ratio": 2.0}


@pytest.mark.parametrize("content, message", [
    (None, "cannot read --baseline"),
    ("{", "is not JSON"),
    ("[1, 2]", "holds a JSON list, not a report of the anchors"),
    ('{"calls": [{"arm": "a", "ratio": 2.0}]}', "is not a report of the anchors (KeyError 'call')"),
    ('{"calls": {"arm": "a"}}', "is not a report of the anchors"),
    ('{"date": "2026-12-21", "machine": "m"}', "holds no ratio of the anchors"),
    ('{"anchors": {"calls": [{"arm": "a", "call": "c", "ratio": "2"}]}}', "not a positive number, the ratio 'a c'"),
    ('{"calls": [{"arm": "a", "call": "c", "ratio": 0}]}', "not a positive number"),
])
def test_a_baseline_that_cannot_serve_is_refused(tmp_path, content, message):
    path = tmp_path / "base.json"
    if content is not None:
        path.write_text(content)
    with pytest.raises(ConfigError) as raised:
        read_baseline(path)
    assert message in str(raised.value) and "\n" not in str(raised.value)


def test_a_baseline_is_an_anchors_report_or_a_bench_file_holding_one(tmp_path):
    anchors = {"date": "d", "calls": [ROW]}
    (tmp_path / "anchors.json").write_text(json.dumps(anchors))
    (tmp_path / "bench.json").write_text(json.dumps({"controllers": {}, "anchors": anchors}))
    assert read_baseline(tmp_path / "anchors.json") == read_baseline(tmp_path / "bench.json") == anchors
    committed = read_baseline(COMMITTED)          # the last full run of benchmarks/anchors.py
    assert committed == json.loads(COMMITTED.read_text()) and len(ratios(committed)) > 20


def _refused(arguments: list[str], monkeypatch) -> str:
    """stderr of `nnsmc bench ARGUMENTS`, which must refuse with status 2 before measuring anything."""
    def measure(**_):
        raise AssertionError("measured before the refusal")

    monkeypatch.setattr(bench, "run_benchmarks", measure)
    out = CliRunner().invoke(main, ["bench", "--no-startup", *arguments])
    assert out.exit_code == 2, out.output
    return out.stderr


def test_the_bench_command_refuses_a_bad_baseline_before_any_measurement(tmp_path, monkeypatch):
    (tmp_path / "bad.json").write_text("{not json")
    written = tmp_path / "bench.json"
    for baseline, message in ((tmp_path / "missing.json", "cannot read --baseline"),
                              (tmp_path / "bad.json", "is not JSON")):
        err = _refused(["--anchors", "--baseline", str(baseline), "--out", str(written)], monkeypatch)
        assert err.startswith("error: ") and message in err and err.count("\n") == 1
    assert not written.exists()


@pytest.mark.parametrize("arguments, message", [
    (["--baseline", "b.json"], "--baseline applies to the anchors: add --anchors"),
    (["--anchor-sections", "calls"], "--anchor-sections applies to the anchors"),
    (["--anchor-rounds", "2"], "--anchor-rounds applies to the anchors"),
    (["--anchors", "--anchor-sections", "calls,nope"], "unknown anchor sections ['nope']"),
])
def test_the_anchor_options_are_checked(arguments, message, monkeypatch):
    err = _refused(arguments, monkeypatch)
    assert err.startswith("error: ") and message in err and err.count("\n") == 1


def _without_the_bench_extra(monkeypatch) -> None:
    real = run.find_spec
    monkeypatch.setattr(run, "find_spec", lambda name: None if name in ("torch", "imageio") else real(name))


def test_without_the_bench_extra_its_sections_are_skipped_unless_named(monkeypatch):
    _without_the_bench_extra(monkeypatch)
    sections, note = run.runnable(list(run.SECTIONS), asked=False)
    assert sections == ["calls", "loop", "accuracy"]
    assert note == "anchors: torch, gym skipped, they need the [bench] extra (pip install 'nnsmc[bench]')"
    with pytest.raises(ConfigError, match=r"torch need .* pip install 'nnsmc\[bench\]'"):
        run.runnable(["calls", "torch"], asked=True)
    assert run.runnable(["calls", "loop"], asked=True) == (["calls", "loop"], None)


def test_the_bench_command_says_what_it_skips_and_runs_the_rest(monkeypatch):
    _without_the_bench_extra(monkeypatch)
    asked = {}

    def measure(**options):
        asked.update(options)
        return {"scenario": {"name": "paper", "duration_s": 1.0, "integrator": "RK4", "runs": 1},
                "robot": {"name": "direct-drive", "joints": 3}, "controllers": {},
                "machine": {"processor": "p", "cores": 2, "python": "3"}}

    monkeypatch.setattr(bench, "run_benchmarks", measure)
    out = CliRunner().invoke(main, ["bench", "--no-startup", "--controllers", "pd", "--anchors"])
    assert out.exit_code == 0, out.output
    assert asked["anchors"] == ["calls", "loop", "accuracy"] and asked["anchor_rounds"] == bench.ANCHOR_ROUNDS
    assert out.stderr.splitlines()[0] == "anchors: torch, gym skipped, they need the [bench] extra " \
                                         "(pip install 'nnsmc[bench]')"
    err = _refused(["--anchors", "--anchor-sections", "calls,gym"], monkeypatch)
    assert err == "error: the anchor sections gym need PyTorch and Gymnasium's MuJoCo environments, from the " \
                  "[bench] extra: pip install 'nnsmc[bench]'\n"


def test_the_calls_section_times_both_sides_on_the_same_results():
    begun = []
    report = run.run_anchors([nnsmc.builtin_robot("direct-drive")], ["calls"], 1, progress=begun.append)
    assert begun == ["anchors: calls"] and set(report) >= {"date", "rounds", "pinocchio", "mujoco", "calls"}
    assert [r["call"].split(" / ")[0] for r in report["calls"]] == [
        "mass_matrix", "bias_torque", "gravity_torque", "inverse_dynamics", "forward_dynamics", "tip_position",
        "tip_jacobian"]
    for row in report["calls"]:
        assert row["nnsmc_us"] > 0 and row["anchor_us"] > 0
        assert row["ratio"] == pytest.approx(row["nnsmc_us"] / row["anchor_us"])
        assert row["max_difference"] < 1e-12          # the same quantity on both sides, or the timing means nothing
    assert bench.stages(["pd"], memory=False, startup=False, anchors=["calls", "gym"]) == [
        "pd", "anchors: calls", "anchors: gym"]


@pytest.mark.slow   # a controller stage, memory and the Gymnasium environment before the anchors: about a minute
def test_bench_with_anchors_writes_the_ratios_and_the_comparison_into_its_json(tmp_path):
    baseline = tmp_path / "base.json"
    baseline.write_text(json.dumps({"date": "then", "calls": [ROW | {"ratio": 1e-9}]}))   # nnsmc surely worse now
    written = tmp_path / "bench.json"
    out = CliRunner().invoke(main, ["bench", "--controllers", "pd", "--repeats", "100", "--runs", "1", "--no-mujoco",
                                    "--no-startup", "--anchors", "--anchor-sections", "calls", "--anchor-rounds", "1",
                                    "--baseline", str(baseline), "--out", str(written)])
    assert out.exit_code == 0, out.output
    anchors = json.loads(written.read_text())["anchors"]
    assert anchors["rounds"] == 1 and len(anchors["calls"]) == 7 and "closed_loop" not in anchors
    assert all(row["arm"] == "direct-drive" and row["ratio"] > 0 for row in anchors["calls"])
    assert anchors["baseline"]["file"] == str(baseline) and anchors["baseline"]["date"] == "then"
    assert [line.split(":")[0] for line in anchors["baseline"]["worse"]] == ["direct-drive mass_matrix / crba"]
    assert "| direct-drive | mass_matrix / crba |" in out.stdout
    assert f"Worse than {baseline} (then) by more than 10 %:\n- direct-drive mass_matrix / crba: " in out.stdout
    assert read_baseline(written) == anchors          # the file serves as the next run's baseline
