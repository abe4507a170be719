"""Results as a library object (repr, plot, tables) and the figures: drawn into the caller's axes,
no backend chosen, zeros kept on the log axis, an aborted run marked, torque scaled to the data."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

import nnsmc
from nnsmc.analysis import plotting
from nnsmc.studies.sweeps.report import axis_label, log_axes, plot_against_axis, with_derived
from nnsmc.studies.sweeps.spec import Sweep


@pytest.fixture(scope="module")
def run() -> nnsmc.Result:
    robot = nnsmc.default_robot()
    return nnsmc.simulate(robot, nnsmc.make_controller("pd", robot), nnsmc.scenario("ptp", duration_s=4.0))


@pytest.fixture(scope="module")
def aborted() -> nnsmc.Result:
    robot = nnsmc.default_robot()
    result = nnsmc.simulate(robot, nnsmc.make_controller("pd", robot), nnsmc.scenario("ptp", duration_s=4.0),
                            max_tip_error_m=2e-4)
    assert not result.completed
    return result


def test_repr_is_one_short_line_naming_the_run(run):
    text = repr(run)
    assert "\n" not in text and len(text) < 250
    for word in ("pd", "ptp", "analytic", "completed", "peak tip error"):
        assert word in text


def test_plot_draws_into_the_given_axes_and_returns_its_figure(run):
    fig = Figure()
    ax = fig.subplots()
    assert run.plot(ax=ax) is fig
    assert len(ax.lines) >= 1
    grid = Figure().subplots(3, 3)
    assert run.plot("joints", ax=grid) is grid[0, 0].figure
    with pytest.raises(ValueError, match="3 x 3"):
        run.plot("joints", ax=ax)
    assert isinstance(run.plot(), Figure)


@pytest.mark.slow
def test_importing_plotting_chooses_no_backend_and_draws_without_pyplot():
    code = ("import matplotlib; matplotlib.use('svg'); "
            "import sys, nnsmc, nnsmc.analysis.plotting, nnsmc.studies.running; "
            "print(matplotlib.get_backend(), 'matplotlib.pyplot' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["svg", "False"]


def test_the_log_tip_error_axis_keeps_exact_zeros(run):
    assert run.tip_error[0] == 0.0
    ax = run.plot().axes[0]
    assert ax.get_yscale() == "symlog"
    assert ax.get_ylim()[0] <= 0.0
    y = ax.lines[0].get_ydata()
    assert y[0] == 0.0 and np.isfinite(ax.transData.transform((0.0, y[0]))).all()


def test_an_aborted_run_is_marked_where_it_stopped_with_the_abort_threshold(aborted):
    ax = aborted.plot().axes[0]
    threshold_mm = 1e3 * aborted.meta["max_tip_error_m"]
    horizontal = [line.get_ydata()[0] for line in ax.lines if len(set(line.get_ydata())) == 1]
    vertical = [line.get_xdata()[0] for line in ax.lines if len(set(line.get_xdata())) == 1]
    assert threshold_mm in horizontal
    assert aborted.t[-1] in vertical
    assert any("abort threshold" in t.get_text() for t in ax.texts)


def test_torque_panels_are_scaled_to_the_data_with_the_limits_named(run):
    fig = run.plot("joints")
    limits = nnsmc.default_robot().torque_limits_Nm
    for j in range(3):
        ax = fig.axes[3 * j + 2]
        low, high = ax.get_ylim()
        span = np.ptp(run.tau[:, j])
        assert high - low < 1.3 * span + 1e-6            # the data fill the panel
        assert f"\u00b1{limits[j]:g}" in ax.get_ylabel()   # the limit is named even off scale
    q_panel = fig.axes[0]
    assert {line.get_label() for line in q_panel.lines} >= {"q", "q_ref"}


def test_small_multiples_draw_one_panel_per_controller(run, aborted):
    results = {f"c{i}": run for i in range(7)} | {"stopped": aborted}
    fig = plotting.plot_tip_error_multiples(results)
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == 8
    assert [ax.get_title(loc="left") for ax in visible][-1] == "stopped (aborted)"


def test_to_pandas_is_a_tidy_long_table_that_holds_every_sample(run):
    frame = run.to_pandas()
    assert list(frame.columns) == ["t", "signal", "component", "value"]
    assert len(frame) == len(run.t) * (9 * 3 + 2 * 3 + 2)
    q2 = frame[(frame["signal"] == "q") & (frame["component"] == "2")]
    np.testing.assert_array_equal(q2["value"].to_numpy(), run.q[:, 1])
    np.testing.assert_array_equal(q2["t"].to_numpy(), run.t)
    assert frame.attrs["meta"]["status"] == "completed"


def test_to_xarray_has_named_dimensions_and_units(run):
    pytest.importorskip("xarray")
    data = run.to_xarray()
    np.testing.assert_array_equal(data["tau"].sel(joint="3").to_numpy(), run.tau[:, 2])
    np.testing.assert_array_equal(data["tip"].sel(axis="z").to_numpy(), run.tip[:, 2])
    assert data["q"].attrs["units"] == "rad" and data["time"].attrs["units"] == "s"


@pytest.mark.slow
def test_figure_style_writes_the_format_asked(tmp_path, run):
    for fmt, magic in (("png", b"\x89PNG"), ("pdf", b"%PDF"), ("svg", b"<?xml")):
        style = plotting.FigureStyle(fmt, dpi=60)
        path = plotting.write_figure(style.path(tmp_path, "tip"), style, plotting.plot_tip_error, run)
        assert path.suffix == f".{fmt}" and path.read_bytes().startswith(magic)
    with pytest.raises(nnsmc.ConfigError, match="format"):
        plotting.FigureStyle("jpeg")


def test_sweep_axes_read_as_words_and_log_uniform_draws_on_a_log_axis():
    assert axis_label("plant.mass_scale") == "plant: mass scale"
    assert axis_label("controller_options.accel_cutoff_hz") == "controller option: accel cutoff [Hz]"
    sweep = Sweep.from_dict({"base": {"controller": "pd"}, "grid": {"gain_scale.kp": [0.25, 1.0, 4.0],
                                                                     "seed": [0, 1]},
                             "random": {"samples": 3, "axes": {"sensor.noise_counts": {"loguniform": [0.1, 10]},
                                                               "plant.mass_scale": {"uniform": [0.8, 1.2]}}}})
    assert log_axes(sweep) == {"gain_scale.kp", "sensor.noise_counts"}


def test_random_draws_are_points_and_binned_bands_not_a_line_through_the_draws():
    rng = np.random.default_rng(0)
    draws = np.exp(rng.uniform(np.log(0.1), np.log(10.0), 200))
    frame = with_derived(pd.DataFrame({"controller": "cnnsmc", "seed": 0, "noise": draws, "error": "",
                                       "steady_state_error_mm": 0.01 * draws}))
    fig = plot_against_axis(frame, "noise", log=True)
    top = fig.axes[0]
    assert top.get_xscale() == "log"
    joined = [line for line in top.lines if line.get_linestyle() != "None" and len(line.get_xdata()) > 2]
    assert joined and all(len(line.get_xdata()) <= 8 for line in joined)   # medians of at most 8 bins
    points = [line for line in top.lines if line.get_linestyle() == "None"]
    assert sum(len(line.get_xdata()) for line in points) == 200
    assert top.collections                                                  # the percentile band
