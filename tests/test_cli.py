"""The `nnsmc` command line through click's CliRunner."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

import nnsmc
from nnsmc.cli import main


def _strict_json(text: str):
    def reject(constant):
        raise ValueError(f"non-standard JSON constant {constant}")
    return json.loads(text, parse_constant=reject)


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "out"
    result = CliRunner().invoke(main, ["demo", "--out", str(out)])
    return out, result


@pytest.mark.slow
def test_demo_writes_its_outputs(demo_run):
    out, result = demo_run
    assert result.exit_code == 0, result.output
    assert "pd on ptp" in result.stdout and "wrote" in result.stdout
    for name in ("summary.json", "pd.npz"):
        assert (out / name).is_file(), name
    # the foundation's demo wrote tip_error.png; the experiment runner names figures per controller
    # (pd_tip_error.png): either is the tip-error figure
    figures = [out / n for n in ("tip_error.png", "pd_tip_error.png") if (out / n).is_file()]
    assert figures, sorted(p.name for p in out.iterdir())
    for fig in figures:
        assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert fig.stat().st_size > 10_000


def test_the_figures_drawn_after_the_last_sample_have_a_bar_of_their_own(demo_run):
    """The samples' bar is full when the last run ends; the figures, still being drawn, are counted
    by a second bar to the last one written (pd_tip_error and pd_joints)."""
    out, result = demo_run
    states = [s.strip() for s in result.stderr.replace("\r", "\n").splitlines() if s.startswith("figures written")]
    assert states and "2/2" in states[-1], result.stderr
    assert all((out / f"pd_{stem}.png").is_file() for stem in ("tip_error", "joints"))


def test_demo_summary_is_strict_json(demo_run):
    out, _ = demo_run
    summary = _strict_json((out / "summary.json").read_text())
    pd = summary["controllers"]["pd"]
    assert pd["status"] == "completed" and pd["diverged"] is False
    assert len(pd["load_peak_error_mm"]) == 1
    assert pd["load_peak_error_mm"][0] > pd["steady_state_error_mm"] >= 0.0


def test_demo_result_file_loads_and_matches_the_summary(demo_run):
    out, _ = demo_run
    res = nnsmc.Result.load(out / "pd.npz")
    assert res.completed
    assert res.t[-1] == pytest.approx(6.0)   # the ptp scenario's default duration
    summary = _strict_json((out / "summary.json").read_text())["controllers"]["pd"]
    assert summary["rms_error_mm"] == pytest.approx(1e3 * np.sqrt(np.mean(res.tip_error ** 2)), rel=1e-12)


def test_bad_duration_exits_2_with_one_line_error():
    result = CliRunner().invoke(main, ["demo", "--out", "unused-never-written", "--duration", "1"])
    assert result.exit_code == 2
    assert result.stderr.startswith("error:")
    assert "duration_s" in result.stderr
    assert "Traceback" not in result.output
    assert len(result.stderr.strip().splitlines()) == 1
    assert isinstance(result.exception, SystemExit)


def test_non_numeric_duration_is_a_usage_error():
    result = CliRunner().invoke(main, ["demo", "--duration", "soon"])
    assert result.exit_code == 2
    assert "Traceback" not in result.output


def test_version():
    result = CliRunner().invoke(main, ["--version"])
    assert result.exit_code == 0
    assert nnsmc.__version__ in result.output


def test_duration_just_past_the_payload_step_does_not_crash(tmp_path):
    # BUG (fails at commit b7e93cd, the foundation; passes once fixed):
    # `nnsmc demo --duration 3.001` is accepted by the scenario (3.001 > payload step at 3.0) but
    # the sampled run ends at 3.000 s (scenarios.py n_samples rounds), the load phase is empty
    # (metrics.py _phase_slice), its peak becomes None and experiment.run_demo's report
    # f"{x:.3f}" (experiment.py, `loads = ...` line) raises TypeError: exit status 1 with a traceback,
    # against the CLI's promise. Fix at the root (see test_simulation / test_metrics BUG tests) and
    # format None as "n/a" in run_demo.
    result = CliRunner().invoke(main, ["demo", "--out", str(tmp_path / "o"), "--duration", "3.001"])
    assert result.exit_code in (0, 2), result.output
    assert not isinstance(result.exception, TypeError)
    if result.exit_code == 2:
        assert result.stderr.startswith("error:")


@pytest.mark.slow
def test_figures_in_the_format_and_resolution_asked(tmp_path):
    out = tmp_path / "svg"
    result = CliRunner().invoke(main, ["demo", "--out", str(out), "--duration", "3.5", "--format", "svg"])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.glob("*.svg")) == ["pd_joints.svg", "pd_tip_error.svg"]
    assert not list(out.glob("*.png"))
    out = tmp_path / "png"
    result = CliRunner().invoke(main, ["demo", "--out", str(out), "--duration", "3.5", "--dpi", "50"])
    assert result.exit_code == 0, result.output
    from matplotlib.image import imread

    assert imread(out / "pd_tip_error.png").shape[1] == 8 * 50       # 8 in wide at 50 dpi


@pytest.mark.parametrize("args", [["sweep"], ["nope"], ["demo", "--duration", "soon"], ["reproduce", "--seed", "-1"],
                                  ["reproduce", "--plant", "moon"], ["--no-such-option"]])
def test_usage_errors_are_one_error_line(args):
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2
    assert result.stderr.startswith("error: ") and len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert "Usage:" not in result.output and "Traceback" not in result.output


@pytest.mark.slow
def test_a_run_that_compiles_kernels_first_says_so_once(tmp_path, monkeypatch):
    """The first run of a law, plant and joint count in a kernel cache names what it compiles and where
    the cache is (minutes of silence otherwise); a second run of the same says nothing of it."""
    from nnsmc import _jit

    monkeypatch.setattr(_jit, "CACHE_DIR", tmp_path / "cache")     # a cache no run has marked yet
    args = ["demo", "--duration", "3.2"]
    first = CliRunner().invoke(main, [*args, "--out", str(tmp_path / "a")])
    assert first.exit_code == 0, first.output
    notices = [line for line in first.stderr.splitlines() if line.startswith("compiling the numerical kernels")]
    assert notices == [notices[0]] and "pd on the analytic plant, 3 joints" in notices[0]
    again = CliRunner().invoke(main, [*args, "--out", str(tmp_path / "b")])
    assert again.exit_code == 0 and "compiling" not in again.stderr
