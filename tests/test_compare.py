"""`nnsmc compare` and the circle tracking scenario."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

import nnsmc
from nnsmc.cli import main

pytestmark = pytest.mark.slow  # every controller on two scenarios, figures


def test_circle_reference_is_a_smooth_circle_at_the_tip():
    scen = nnsmc.scenario("circle", radius_m=0.08, laps=1.0, duration_s=4.0)
    t = np.arange(scen.n_samples) * scen.sample_time_s
    q, qd, qdd = scen.trajectory.sample(t)
    robot = nnsmc.default_robot()
    tips = np.array([nnsmc.tip_position(robot, qk) for qk in q])
    centre = nnsmc.tip_position(robot, [1.0, 1.0, 1.5])
    cruise = (t > 0.5) & (t < 2.5)
    np.testing.assert_allclose(np.linalg.norm(tips[cruise] - centre, axis=1), 0.08, atol=1e-9)
    assert np.abs(qd[0]).max() < 1e-12 and np.abs(qd[-1]).max() < 1e-12        # from and back to rest
    np.testing.assert_allclose(np.gradient(q, t, axis=0)[1:-1], qd[1:-1], atol=1e-3)
    np.testing.assert_allclose(np.gradient(qd, t, axis=0)[1:-1], qdd[1:-1], atol=2e-2)


def test_an_unreachable_circle_is_rejected():
    with pytest.raises(nnsmc.ConfigError, match="unreachable"):
        nnsmc.scenario("circle", radius_m=0.5)          # the arm reaches 0.86 m; the centre is 0.63 m out


def test_compare_writes_tables_plots_and_winners(tmp_path):
    out = tmp_path / "cmp"
    result = CliRunner().invoke(main, ["compare", "--controllers", "pd,dnnsmc", "--out", str(out)],
                                catch_exceptions=False)
    assert result.exit_code == 0, result.output
    report = (out / "compare.md").read_text()
    assert "## Scenario `paper`" in report and "## Scenario `circle`" in report
    assert "Lowest value per metric" in report and "**dnnsmc**" in report
    # PD has no integral action: on the paper arm it rests 2.6 mm off while the payload is on
    assert "| status | missed aim: load1, load3 rest above 1 mm | completed |" in report
    for scen in ("paper", "circle"):
        summary = json.loads((out / scen / "summary.json").read_text())
        assert set(summary["controllers"]) == {"pd", "dnnsmc"}
        assert (out / scen / "dnnsmc_tip_error.png").is_file()


def test_compare_bad_input_exits_2(tmp_path):
    runner = CliRunner()
    for args in (["--controllers", "pd,nope"], ["--plant", "bullet"], ["--mismatch", "mass=-2"]):
        result = runner.invoke(main, ["compare", *args, "--out", str(tmp_path / "x")])
        assert result.exit_code == 2, args
        assert not (tmp_path / "x").exists()


def test_compare_progress_names_each_run_by_scenario_and_controller_and_reaches_the_total(tmp_path):
    from nnsmc.cli.options import _ProgressBar
    from nnsmc.sim.scenarios import scenario
    from nnsmc.studies.running import COMPARE_SCENARIOS, run_comparison

    calls = []
    run_comparison(["pd", "ctc"], tmp_path, plant={"name": "analytic"}, progress=lambda *a: calls.append(a))
    labels = list(dict.fromkeys(label for label, _, _ in calls))
    assert labels == ["paper/pd", "paper/ctc", "circle/pd", "circle/ctc"]
    total = 2 * sum(scenario(s).n_samples for s in COMPARE_SCENARIOS)
    bar = _ProgressBar(total)
    for call in calls:
        bar.update(*call)
    assert bar.n == total
    bar.close()
    circle = (tmp_path / "circle" / "summary.md").read_text()
    assert "practically zero" not in circle and " / " not in circle      # no paper column for circle
    assert " / " in (tmp_path / "paper" / "summary.md").read_text()
