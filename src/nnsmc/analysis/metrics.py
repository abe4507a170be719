"""Scores of a run, pure functions of a Result (docs/METRICS.md defines each one precisely).

Phases come from the scenario: "ptp" from t = 0 to the first payload change, then "loadK" from the
K-th payload change to the next (or to the end). Errors are the task-space tip error of Eq. (40).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .result import Result

SETTLING_TOLERANCE_M = 1e-4   # the paper's 0.1 mm static-error aim
STEADY_WINDOW_S = 0.5         # final stretch of each phase averaged for its steady-state error
AIM_M = 1e-3                  # a completed run rests within this of the reference tip in every phase, or
                              # "missed aim" (the paper's loosest rest figure: SDNNSMC's 1 mm)


@dataclass(frozen=True)
class PhaseMetrics:
    label: str
    start_s: float
    end_s: float
    peak_error_m: float
    settling_time_s: float        # NaN if the error is above tolerance at the phase's end
    steady_state_error_m: float


def _phase_slice(result: Result, start_s: float, end_s: float, last: bool) -> slice:
    """Samples of the phase [start, end); the last phase also holds the run's final sample."""
    ts = result.sample_time_s
    lo = int(round(start_s / ts))
    hi = len(result.t) if last else min(int(round(end_s / ts)), len(result.t))
    return slice(lo, max(hi, lo))


def settling_time(t: np.ndarray, error: np.ndarray, start_s: float,
                  tolerance_m: float = SETTLING_TOLERANCE_M) -> float:
    """Time from start_s until the error enters the band [0, tolerance] for the rest of the given
    samples: (last sample above tolerance) + Ts - start_s; 0 if never above; NaN if still above at the
    end of the samples, or if there are none."""
    if len(error) == 0:
        return math.nan
    above = np.nonzero(~(error <= tolerance_m))[0]
    if above.size == 0:
        return 0.0
    if above[-1] == len(error) - 1:
        return math.nan
    ts = t[1] - t[0] if len(t) > 1 else 0.0
    return float(t[above[-1]] + ts - start_s)


def phase_metrics(result: Result, *, tolerance_m: float = SETTLING_TOLERANCE_M,
                  steady_window_s: float = STEADY_WINDOW_S) -> list[PhaseMetrics]:
    """Peak error, settling time and steady-state error of each phase the run reached."""
    out = []
    phases = result.meta["scenario"]["phases"]
    for i, phase in enumerate(phases):
        if phase["start_s"] > result.t[-1]:
            break
        sl = _phase_slice(result, phase["start_s"], phase["end_s"], last=i == len(phases) - 1)
        err = result.tip_error[sl]
        t = result.t[sl]
        n_window = max(1, int(round(steady_window_s / result.sample_time_s)))
        out.append(PhaseMetrics(
            label=phase["label"], start_s=phase["start_s"], end_s=phase["end_s"],
            peak_error_m=float(np.max(err)) if len(err) else math.nan,
            settling_time_s=settling_time(t, err, phase["start_s"], tolerance_m),
            steady_state_error_m=float(np.mean(err[-n_window:])) if len(err) else math.nan,
        ))
    return out


def _applied(result: Result) -> np.ndarray:
    """Rows of applied torque that were computed (an aborted run's last row has none)."""
    tau = result.tau
    return tau[np.all(np.isfinite(tau), axis=1)]


def rms_error(result: Result) -> float:
    """Root mean square of the tip error over the whole run, m."""
    return float(np.sqrt(np.mean(result.tip_error ** 2)))


def torque_rms(result: Result) -> np.ndarray:
    """(n,) root mean square of the applied torque per joint, N m."""
    tau = _applied(result)
    return np.sqrt(np.mean(tau ** 2, axis=0)) if len(tau) else np.full(tau.shape[1], np.nan)


def torque_variation(result: Result) -> np.ndarray:
    """(n,) chattering: total variation of the applied torque per joint per second, N m/s."""
    tau = _applied(result)
    if len(tau) < 2:
        return np.zeros(tau.shape[1])
    return np.sum(np.abs(np.diff(tau, axis=0)), axis=0) / ((len(tau) - 1) * result.sample_time_s)


def saturation_time(result: Result, torque_limits_Nm: np.ndarray) -> np.ndarray:
    """(n,) seconds each joint spent with its commanded torque at or beyond its motor limit."""
    at_limit = np.abs(np.nan_to_num(result.tau_cmd)) >= np.asarray(torque_limits_Nm) * (1.0 - 1e-12)
    return np.sum(at_limit, axis=0) * result.sample_time_s


def max_abs_torque(result: Result) -> np.ndarray:
    """(n,) largest applied torque per joint, N m."""
    tau = _applied(result)
    return np.max(np.abs(tau), axis=0) if len(tau) else np.full(tau.shape[1], np.nan)


def summary(result: Result, torque_limits_Nm: np.ndarray, *,
            tolerance_m: float = SETTLING_TOLERANCE_M) -> dict:
    """The summary schema of a run (docs/METRICS.md), errors in mm, plain JSON-able values."""
    phases = phase_metrics(result, tolerance_m=tolerance_m)
    ptp = phases[0]
    loads = phases[1:]

    def mm(x: float) -> float | None:
        return None if math.isnan(x) else 1e3 * x

    def s(x: float) -> float | None:
        return None if math.isnan(x) else x

    missed = [p.label for p in phases if p.steady_state_error_m > AIM_M]     # NaN (no rest measured) is not
    return {
        "status": result.meta.get("status"),
        "message": result.meta.get("message", ""),
        "diverged": not result.completed,
        "outcome": "diverged" if not result.completed else ("missed aim" if missed else "completed"),
        "aim_mm": 1e3 * AIM_M,
        "missed_aim_phases": missed if result.completed else [],
        "ptp_peak_error_mm": mm(ptp.peak_error_m),
        "ptp_settling_time_s": s(ptp.settling_time_s),
        "load_peak_error_mm": [mm(p.peak_error_m) for p in loads],
        "load_settling_time_s": [s(p.settling_time_s) for p in loads],
        "steady_state_error_mm": mm(max(p.steady_state_error_m for p in phases)),
        "phase_steady_state_error_mm": [mm(p.steady_state_error_m) for p in phases],
        "rms_error_mm": mm(rms_error(result)),
        "max_abs_torque_Nm": max_abs_torque(result).tolist(),
        "torque_rms_Nm": torque_rms(result).tolist(),
        "torque_variation_Nm_per_s": torque_variation(result).tolist(),
        "saturation_time_s": saturation_time(result, torque_limits_Nm).tolist(),
        "settling_tolerance_mm": 1e3 * tolerance_m,
        "phases": [asdict(p) for p in phases],
    }
