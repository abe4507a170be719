"""The distance of a run to the paper's reported figures (paper.py): a pure function of a summary."""

from __future__ import annotations

import math

import pytest

from nnsmc.analysis.paper import MISSING_DECADES, PAPER_FIGURES, decades_outside, figure_distances, paper_distance


def _summary(ptp=4.0, ptp_settle=2.0, loads=(4.5,) * 4, settles=(1.0,) * 4, steady=0.01, diverged=False):
    return {"diverged": diverged, "ptp_peak_error_mm": ptp, "ptp_settling_time_s": ptp_settle,
            "load_peak_error_mm": list(loads), "load_settling_time_s": list(settles),
            "steady_state_error_mm": steady}


def test_decades_outside_an_interval():
    assert decades_outside(4.5, (4.0, 5.0)) == 0.0
    assert decades_outside(50.0, (4.0, 5.0)) == pytest.approx(1.0)
    assert decades_outside(0.4, (4.0, 5.0)) == pytest.approx(1.0)
    assert decades_outside(1e-9, (0.0, 0.1)) == 0.0              # "practically zero": no lower bound
    assert decades_outside(None, (4.0, 5.0)) == MISSING_DECADES
    assert decades_outside(math.nan, (4.0, 5.0)) == MISSING_DECADES


def test_a_run_matching_every_figure_is_at_distance_zero():
    assert paper_distance("cnnsmc", _summary()) == 0.0


def test_distance_is_the_mean_over_the_controllers_figures():
    # CNNSMC: PTP peak, PTP settling, 4 load peaks, 4 load settlings, steady state: 11 figures
    far = _summary(ptp=40.0)                                     # one figure, 40 / 5 mm: log10(8) decades
    assert len(figure_distances("cnnsmc", far)) == 11
    assert paper_distance("cnnsmc", far) == pytest.approx(math.log10(40.0 / 5.0) / 11)
    # SCNNSMC reports only the first and last load peaks
    assert {k for k in figure_distances("scnnsmc", _summary()) if k.startswith("load_peak")} == \
        {"load_peak_error_mm_1", "load_peak_error_mm_4"}


def test_unsettled_diverged_or_missing_values_count_the_missing_penalty():
    unsettled = _summary(settles=(1.0, None, 1.0, 1.0))
    assert figure_distances("cnnsmc", unsettled)["load_settling_time_s_2"] == MISSING_DECADES
    diverged = figure_distances("dnnsmc", _summary(diverged=True))
    assert set(diverged.values()) == {MISSING_DECADES}
    short = _summary(loads=(4.5,), settles=(1.0,))               # a run with one load change
    assert figure_distances("cnnsmc", short)["load_peak_error_mm_3"] == MISSING_DECADES


def test_controllers_the_paper_does_not_report_have_no_distance():
    assert paper_distance("pd", _summary()) is None
    assert set(PAPER_FIGURES) == {"cnnsmc", "dnnsmc", "scnnsmc", "sdnnsmc"}


def test_sweep_report_ranks_the_settings_by_their_mean_distance():
    import pandas as pd

    from nnsmc.studies.sweeps.report import closest_to_paper

    frame = pd.DataFrame({"controller": ["cnnsmc", "dnnsmc"] * 3,
                          "controller_options.output_scale": ["[1, 1]"] * 2 + ["[1, 10]"] * 2 + ["[10, 100]"] * 2,
                          "paper_distance": [0.5, 0.7, 0.1, None, 0.2, 0.3]})
    lines = closest_to_paper(frame, ["controller", "controller_options.output_scale"])
    rows = [line for line in lines if line.startswith("| [")]
    # [10, 100]: mean 0.25; [1, 1]: 0.6; [1, 10]: a failed run counts MISSING_DECADES -> (0.1 + 2) / 2
    assert [r.split(" | ")[0] for r in rows] == ["| [10, 100]", "| [1, 1]", "| [1, 10]"]
    assert "0.250" in rows[0] and "1.050" in rows[2]
    assert closest_to_paper(frame.drop(columns="paper_distance"), ["controller_options.output_scale"]) == []
