"""Metrics on synthetic signals and results with known answers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import nnsmc
from nnsmc.analysis import metrics
from nnsmc.analysis.metrics import phase_metrics, saturation_time, settling_time, torque_variation
from nnsmc.studies.running import json_safe

TOL = metrics.SETTLING_TOLERANCE_M   # 0.1 mm


# --- settling time --------------------------------------------------------------------------------

def test_settling_time_known_answer():
    ts = 0.01
    t = 2.0 + np.arange(100) * ts
    err = np.full(100, 1e-5)
    err[:30] = 1e-3                        # above the band until the sample at t = 2.29
    err[12] = 5e-5                         # a dip inside the band does not count as settled
    assert settling_time(t, err, 2.0) == pytest.approx(0.30, abs=1e-12)
    # the start of the phase is the reference, not the first sample
    assert settling_time(t, err, 1.9) == pytest.approx(0.40, abs=1e-12)


def test_settling_time_edge_cases():
    t = np.arange(50) * 0.002
    assert settling_time(t, np.zeros(50), 0.0) == 0.0                      # never above
    assert math.isnan(settling_time(t, np.full(50, 1.0), 0.0))             # never settles
    late = np.zeros(50)
    late[-1] = 1.0
    assert math.isnan(settling_time(t, late, 0.0))                         # above at the very end
    assert math.isnan(settling_time(t[:0], np.zeros(0), 0.0))              # no samples
    exactly = np.full(50, TOL)                                             # on the boundary is inside
    assert settling_time(t, exactly, 0.0) == 0.0
    nan_err = np.zeros(50)
    nan_err[10] = np.nan                                                   # NaN counts as above
    assert settling_time(t, nan_err, 0.0) == pytest.approx(t[10] + 0.002)
    assert settling_time(t, np.where(t < 0.05, 1e-3, 0.0), 0.0, tolerance_m=1e-2) == 0.0


# --- a synthetic result ---------------------------------------------------------------------------

TS = 0.01


def _result(n=201, tip_error=None, tau=None, tau_cmd=None, phases=None, status="completed"):
    t = np.arange(n) * TS
    z3 = np.zeros((n, 3))
    phases = phases if phases is not None else [
        {"label": "ptp", "start_s": 0.0, "end_s": 1.0},
        {"label": "load1", "start_s": 1.0, "end_s": 2.0},
    ]
    tau = z3 if tau is None else tau
    return nnsmc.Result(
        t=t, q_ref=z3, qd_ref=z3, qdd_ref=z3, q=z3, qd=z3, q_meas=z3, qd_meas=z3,
        tau_cmd=tau if tau_cmd is None else tau_cmd, tau=tau, payload_kg=np.zeros(n), tip_ref=z3, tip=z3,
        tip_error=np.zeros(n) if tip_error is None else tip_error,
        meta={"status": status, "message": "", "sample_time_s": TS,
              "scenario": {"name": "synthetic", "duration_s": (n - 1) * TS, "phases": phases,
                           "payload_changes": [{"time_s": p["start_s"], "mass_kg": 1.0} for p in phases[1:]]}},
    )


def _two_phase_error():
    err = np.zeros(201)
    err[0:50] = 1e-3
    err[10] = 5e-3                 # ptp peak
    err[50:100] = 2e-5             # ptp steady
    err[100:130] = 2e-3            # load step: above the band for 1.00 .. 1.29 s
    err[105] = 4e-3                # load peak
    err[130:201] = 3e-5            # load steady (the final sample included)
    return err


def test_phase_metrics_known_answers():
    phases = phase_metrics(_result(tip_error=_two_phase_error()))
    assert [p.label for p in phases] == ["ptp", "load1"]
    ptp, load = phases
    assert (ptp.start_s, ptp.end_s, load.start_s, load.end_s) == (0.0, 1.0, 1.0, 2.0)
    assert ptp.peak_error_m == 5e-3
    assert ptp.settling_time_s == pytest.approx(0.50, abs=1e-12)
    assert ptp.steady_state_error_m == pytest.approx(2e-5, rel=1e-12)
    assert load.peak_error_m == 4e-3
    assert load.settling_time_s == pytest.approx(0.30, abs=1e-12)
    assert load.steady_state_error_m == pytest.approx(3e-5, rel=1e-12)


def test_phase_metrics_steady_window_and_tolerance():
    err = _two_phase_error()
    err[90:100] = 1e-5             # the last 0.1 s of the ptp phase
    ptp = phase_metrics(_result(tip_error=err), steady_window_s=0.1)[0]
    assert ptp.steady_state_error_m == pytest.approx(1e-5, rel=1e-12)
    loose = phase_metrics(_result(tip_error=err), tolerance_m=1.5e-3)[0]
    assert loose.settling_time_s == pytest.approx(0.11, abs=1e-12)   # only the 5 mm peak at t = 0.10 is above


def test_phase_metrics_of_an_aborted_run_stop_at_the_last_sample():
    res = _result(n=80, tip_error=np.full(80, 1e-3), status="aborted")  # stopped at 0.79 s, in the ptp phase
    phases = phase_metrics(res)
    assert [p.label for p in phases] == ["ptp"]
    assert math.isnan(phases[0].settling_time_s)


def test_summary_is_strict_json_in_mm(robot):
    res = _result(tip_error=_two_phase_error())
    summary = metrics.summary(res, robot.torque_limits_Nm)
    text = json.dumps(summary, allow_nan=False)
    assert json.loads(text)["ptp_peak_error_mm"] == pytest.approx(5.0)
    assert summary["load_peak_error_mm"] == [pytest.approx(4.0)]
    assert summary["ptp_settling_time_s"] == pytest.approx(0.5)
    assert summary["load_settling_time_s"] == [pytest.approx(0.3)]
    assert summary["steady_state_error_mm"] == pytest.approx(0.03)
    assert summary["diverged"] is False
    assert summary["rms_error_mm"] == pytest.approx(1e3 * np.sqrt(np.mean(_two_phase_error() ** 2)))


def test_summary_of_unsettled_run_uses_null():
    res = _result(tip_error=np.full(201, 1e-3))
    summary = metrics.summary(res, np.array([1.0, 1.0, 1.0]))
    assert summary["ptp_settling_time_s"] is None
    assert summary["load_settling_time_s"] == [None]
    # the per-phase records keep NaN; what is written to disk goes through json_safe (strict JSON)
    assert math.isnan(summary["phases"][0]["settling_time_s"])
    safe = json_safe(summary)
    assert safe["phases"][0]["settling_time_s"] is None
    json.dumps(safe, allow_nan=False)


# --- torque metrics -----------------------------------------------------------------------------

def test_saturation_time():
    limits = np.array([10.0, 20.0, 30.0])
    cmd = np.zeros((201, 3))
    cmd[:37, 0] = 10.0                    # exactly at the limit counts
    cmd[50:63, 1] = -25.0                 # beyond, negative side
    cmd[:, 2] = 30.0 * (1 - 1e-6)         # just below never counts
    res = _result(tau=np.clip(cmd, -limits, limits), tau_cmd=cmd)
    np.testing.assert_allclose(saturation_time(res, limits), [37 * TS, 13 * TS, 0.0], rtol=1e-12)


def test_torque_variation():
    n = 201
    tau = np.zeros((n, 3))
    tau[:, 0] = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)   # chattering +-1 every sample
    tau[:, 1] = np.linspace(0.0, 10.0, n)                     # a smooth ramp
    tau[:, 2] = 7.0                                           # constant
    res = _result(tau=tau)
    duration = (n - 1) * TS
    np.testing.assert_allclose(torque_variation(res), [2.0 * (n - 1) / duration, 10.0 / duration, 0.0],
                               rtol=1e-12)
    np.testing.assert_allclose(metrics.torque_rms(res), [1.0, np.sqrt(np.mean(tau[:, 1] ** 2)), 7.0])
    np.testing.assert_allclose(metrics.max_abs_torque(res), [1.0, 10.0, 7.0])
    assert np.array_equal(torque_variation(_result(n=1)), np.zeros(3))


def test_final_sample_belongs_to_the_last_phase():
    # BUG (fails at commit b7e93cd, the foundation; passes once fixed):
    # metrics.py _phase_slice (line 33) ends every phase at round(end_s / Ts) exclusive, so the
    # last phase never includes the run's final sample at t = duration_s: a spike there is ignored by
    # the peak, the settling time and the steady-state error (rms_error does count it). Together with
    # the sampled-horizon rounding (see test_simulation) this leaves a phase empty and crashes the
    # demo. Fix: for the last phase use hi = len(result.t) (phases are [start, end) except the last,
    # which is [start, end]).
    err = _two_phase_error()
    err[-1] = 9e-3
    load = phase_metrics(_result(tip_error=err))[1]
    assert load.peak_error_m == 9e-3
    assert math.isnan(load.settling_time_s)


def test_a_completed_run_whose_phase_rests_beyond_the_aim_missed_its_aim(robot):
    """The outcome says what happened: completed (every phase rests within AIM_M, 1 mm), missed aim
    (naming the phases that rest farther), or diverged (the run stopped)."""
    err = _two_phase_error()
    assert metrics.summary(_result(tip_error=err), robot.torque_limits_Nm)["outcome"] == "completed"
    err[130:201] = 1.5e-3                        # load1 rests 1.5 mm off: completed, but not at the aim
    missed = metrics.summary(_result(tip_error=err), robot.torque_limits_Nm)
    assert (missed["outcome"], missed["missed_aim_phases"], missed["aim_mm"]) == ("missed aim", ["load1"], 1.0)
    assert missed["status"] == "completed" and missed["diverged"] is False
    aborted = metrics.summary(_result(tip_error=err, status="aborted"), robot.torque_limits_Nm)
    assert (aborted["outcome"], aborted["missed_aim_phases"]) == ("diverged", [])
