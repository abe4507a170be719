"""What the paper reports (Section 2.2), as text beside measured values and as numeric figures, and
the distance of a run of the `paper` scenario to those figures (docs/RESULTS.md, "distance to the
paper").

Every reported number becomes an interval [lo, hi] in its unit (mm or s): a single number p is read
as p / 1.25 .. 1.25 p (the paper reads its figures off plots), a range as given, "practically zero"
as at most the paper's 0.1 mm aim. The distance of a measured value m to [lo, hi] is how many decades
it lies outside, max(0, log10(lo / m), log10(m / hi)); a run's distance is the mean over the figures
reported for its controller. A diverged run, an unsettled phase whose settling time the paper
reports, or a missing value counts MISSING_DECADES for that figure.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

# Section 2.2, as reported (strings: the paper gives ranges and words, not only numbers)
PAPER_REPORTED: dict[str, dict[str, str]] = {
    "cnnsmc": {"ptp_peak": "4", "ptp_settle": "2", "load_peak": "4-5", "load_settle": "1",
               "steady": "practically zero", "step": "1750 (with kinematics, interpolation)"},
    "dnnsmc": {"ptp_peak": "16", "ptp_settle": "longer than CNNSMC", "load_peak": "4-5", "load_settle": "2",
               "steady": "almost zero", "step": "1050 (all three axes)"},
    "scnnsmc": {"ptp_peak": "32", "ptp_settle": "about 5", "load_peak": "66 falling to 5",
                "load_settle": "2", "steady": "falls over the experiment", "step": "not given"},
    "sdnnsmc": {"ptp_peak": "18", "ptp_settle": "not given", "load_peak": "10-17", "load_settle": "5",
                "steady": "0.5-1", "step": "not given"},
}

POINT_BAND = 1.25
AIM_MM = 0.1
MISSING_DECADES = 2.0
Interval = tuple[float, float]


def _point(p: float) -> Interval:
    return (p / POINT_BAND, p * POINT_BAND)


# The numeric figures: per controller, per metric of the run summary (docs/METRICS.md), an interval;
# for the per-event lists, one interval per load change (None: not reported for that event).
PAPER_FIGURES: dict[str, dict[str, Any]] = {
    "cnnsmc": {"ptp_peak_error_mm": _point(4.0), "ptp_settling_time_s": _point(2.0),
               "load_peak_error_mm": [(4.0, 5.0)] * 4, "load_settling_time_s": [_point(1.0)] * 4,
               "steady_state_error_mm": (0.0, AIM_MM)},
    "dnnsmc": {"ptp_peak_error_mm": _point(16.0),
               "load_peak_error_mm": [(4.0, 5.0)] * 4, "load_settling_time_s": [_point(2.0)] * 4,
               "steady_state_error_mm": (0.0, AIM_MM)},
    "scnnsmc": {"ptp_peak_error_mm": _point(32.0), "ptp_settling_time_s": _point(5.0),
                "load_peak_error_mm": [_point(66.0), None, None, _point(5.0)],
                "load_settling_time_s": [_point(2.0)] * 4},
    "sdnnsmc": {"ptp_peak_error_mm": _point(18.0),
                "load_peak_error_mm": [(10.0, 17.0)] * 4, "load_settling_time_s": [_point(5.0)] * 4,
                "steady_state_error_mm": (0.5, 1.0)},
}


def decades_outside(value: float | None, interval: Interval) -> float:
    """How many decades `value` lies outside [lo, hi] (0 inside; MISSING_DECADES if None)."""
    if value is None or not math.isfinite(value):
        return MISSING_DECADES
    lo, hi = interval
    value = max(value, 1e-12)
    return max(0.0, math.log10(lo / value) if lo > 0 else 0.0, math.log10(value / hi))


def figure_distances(controller: str, summary: Mapping[str, Any]) -> dict[str, float]:
    """The distance of each reported figure of `controller` (name -> decades) for one run's summary
    (metrics.summary of a `paper` scenario run); {} for a controller the paper does not report."""
    figures = PAPER_FIGURES.get(controller, {})
    diverged = bool(summary.get("diverged"))
    out: dict[str, float] = {}
    for metric, target in figures.items():
        if isinstance(target, list):
            measured: Sequence[Any] = summary.get(metric) or []
            for i, interval in enumerate(target):
                if interval is not None:
                    value = measured[i] if i < len(measured) and not diverged else None
                    out[f"{metric}_{i + 1}"] = decades_outside(value, interval)
        else:
            out[metric] = decades_outside(None if diverged else summary.get(metric), target)
    return out


def paper_distance(controller: str, summary: Mapping[str, Any]) -> float | None:
    """Mean distance in decades of one run to every figure the paper reports for its controller
    (module docstring); None for a controller the paper does not report."""
    distances = figure_distances(controller, summary)
    return sum(distances.values()) / len(distances) if distances else None
