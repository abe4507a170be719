"""The closed loop: records, torque limits, events, aborts, determinism, the result file, scenarios."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pytest
from _helpers import DESIGN_PD, ROBOT, hold_scenario

import nnsmc
from nnsmc.analysis.result import SERIES
from nnsmc.controllers.base import Controller

TS = 0.002


@pytest.fixture(scope="module")
def ptp_run(robot):
    scen = nnsmc.scenario("ptp", duration_s=4.0, payload_time_s=3.0)
    return scen, nnsmc.simulate(robot, nnsmc.make_controller("pd", robot, **DESIGN_PD), scen)


# --- tiny custom controllers (not registered) --------------------------------------------------

@dataclass(frozen=True)
class _NoOptions:
    value: float = 0.0


class ConstantTorque(Controller):
    """Returns the same torque every sample (not registered: simulate takes any Controller)."""

    name = "constant-test"
    Options = _NoOptions

    def __init__(self, robot, torque, **kwargs):
        super().__init__(robot, _NoOptions(), **kwargs)
        self.torque = np.asarray(torque, dtype=np.float64)
        self.calls = 0

    def _reset(self):
        self.calls = 0

    def _step(self, q, qd, q_ref, qd_ref, qdd_ref):
        self.calls += 1
        return self.torque.copy()


class NaNAfter(ConstantTorque):
    """Holds against gravity, then returns NaN from the `bad_from`-th call on."""

    def __init__(self, robot, bad_from, **kwargs):
        super().__init__(robot, np.zeros(3), **kwargs)
        self.bad_from = bad_from

    def _step(self, q, qd, q_ref, qd_ref, qdd_ref):
        self.calls += 1
        if self.calls > self.bad_from:
            return np.array([0.0, np.nan, 0.0])
        return nnsmc.gravity_torque(self.robot, q)


WALL_CLOCK_META = ("step_time_us",)   # measured timings: legitimately differ between identical runs


def _deterministic_meta(meta):
    return {k: v for k, v in meta.items() if k not in WALL_CLOCK_META}


# --- the PTP run ------------------------------------------------------------------------------

def test_result_arrays_have_consistent_shapes(ptp_run):
    scen, res = ptp_run
    n = scen.n_samples
    assert n == 2001
    assert res.completed and res.meta["status"] == "completed" and res.meta["message"] == ""
    for name in ("t", "payload_kg", "tip_error"):
        assert getattr(res, name).shape == (n,), name
    for name in ("q_ref", "qd_ref", "qdd_ref", "q", "qd", "q_meas", "qd_meas", "tau_cmd", "tau",
                 "tip_ref", "tip"):
        assert getattr(res, name).shape == (n, 3), name
    for name in SERIES:
        assert getattr(res, name).dtype == np.float64
        assert np.all(np.isfinite(getattr(res, name))), name
    np.testing.assert_allclose(res.t, np.arange(n) * TS)
    assert res.sample_time_s == TS


def test_recorded_series_are_consistent_with_each_other(robot, ptp_run):
    scen, res = ptp_run
    q_ref, qd_ref, qdd_ref = scen.trajectory.sample(res.t)
    np.testing.assert_array_equal(res.q_ref, q_ref)
    np.testing.assert_array_equal(res.qd_ref, qd_ref)
    np.testing.assert_array_equal(res.qdd_ref, qdd_ref)
    np.testing.assert_array_equal(res.q[0], np.zeros(3))
    np.testing.assert_array_equal(res.qd[0], np.zeros(3))
    for k in (0, 500, 1500, 2000):
        np.testing.assert_allclose(res.tip[k], nnsmc.tip_position(robot, res.q[k]), atol=1e-15)
        np.testing.assert_allclose(res.tip_ref[k], nnsmc.tip_position(robot, res.q_ref[k]), atol=1e-15)
    np.testing.assert_allclose(res.tip_error, np.linalg.norm(res.tip - res.tip_ref, axis=1), atol=1e-15)
    # the controller saw encoder angles: within half a count of the truth
    res_rad = nnsmc.SensorConfig().resolution_rad
    assert np.all(np.abs(res.q_meas - res.q) <= 0.5 * res_rad * (1 + 1e-9))
    # payload record: 0 before the step, 5 kg from the sample at 3.0 s on
    k3 = int(round(3.0 / TS))
    assert np.all(res.payload_kg[:k3] == 0.0) and np.all(res.payload_kg[k3:] == 5.0)


def test_applied_torque_never_exceeds_limits(robot, ptp_run):
    _, res = ptp_run
    limits = robot.torque_limits_Nm
    assert np.all(np.abs(res.tau) <= limits)
    np.testing.assert_array_equal(res.tau, np.clip(res.tau_cmd, -limits, limits))
    # a move fast enough that the PD asks for more than the motors have
    fast = nnsmc.scenario("ptp", move_duration_s=0.3, duration_s=0.6, payload_time_s=0.5)
    res = nnsmc.simulate(robot, nnsmc.make_controller("pd", robot), fast)
    recorded = np.isfinite(res.tau_cmd).all(axis=1)          # every sample up to a stop, if any
    assert recorded.sum() > 100
    assert np.any(np.abs(res.tau_cmd[recorded]) > limits)
    assert np.all(np.abs(res.tau[recorded]) <= limits)
    np.testing.assert_array_equal(res.tau[recorded], np.clip(res.tau_cmd[recorded], -limits, limits))


def test_pd_tracks_the_move(ptp_run):
    _, res = ptp_run
    k3 = int(round(3.0 / TS))
    assert res.tip_error[:k3].max() < 0.02      # PD tracks the 1 s move within 2 cm
    assert res.tip_error[k3 - 1] < 1e-4         # and is at rest on target before the payload step


def test_payload_step_raises_tip_error_by_the_physical_amount(robot, ptp_run):
    """Not ignored: the 5 kg step raises the error sharply, and at rest after it the PD stiffness
    carries exactly the payload's gravity torque the nominal compensation does not know about."""
    _, res = ptp_run
    k3 = int(round(3.0 / TS))
    assert res.tip_error[k3:].max() > 100 * res.tip_error[k3 - 1]
    assert res.tip_error[k3:].max() > 5e-3
    q_end = res.q[-1]
    assert np.max(np.abs(res.qd[-1])) < 1e-2   # settled again
    kp = np.array(DESIGN_PD["kp"])
    carried = kp * (res.q_ref[-1] - q_end)
    payload_gravity = nnsmc.gravity_torque(robot.with_payload(5.0), q_end) - nnsmc.gravity_torque(robot, q_end)
    np.testing.assert_allclose(carried, payload_gravity, rtol=0, atol=0.5)


def test_same_seed_same_result_bit_for_bit(robot, ptp_run):
    scen, res = ptp_run
    again = nnsmc.simulate(robot, nnsmc.make_controller("pd", robot, **DESIGN_PD), scen, seed=0)
    for name in SERIES:
        np.testing.assert_array_equal(getattr(again, name), getattr(res, name), err_msg=name)
    assert _deterministic_meta(again.meta) == _deterministic_meta(res.meta)


def test_same_seed_same_noisy_result_different_seed_differs(robot):
    scen = hold_scenario(duration_s=0.3)
    noisy = nnsmc.SensorConfig(noise_counts=3.0)
    runs = [nnsmc.simulate(robot, nnsmc.make_controller("pd", robot), scen, sensor=noisy, seed=s)
            for s in (4, 4, 5)]
    np.testing.assert_array_equal(runs[0].q_meas, runs[1].q_meas)
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    assert not np.array_equal(runs[0].q_meas, runs[2].q_meas)
    assert runs[0].meta["seed"] == 4


def test_save_load_round_trip_is_exact(ptp_run, tmp_path):
    _, res = ptp_run
    path = res.save(tmp_path / "sub" / "run")
    assert path.name == "run.npz" and path.exists()
    loaded = nnsmc.Result.load(path)
    for name in SERIES:
        got = getattr(loaded, name)
        np.testing.assert_array_equal(got, getattr(res, name), err_msg=name)
        assert got.dtype == getattr(res, name).dtype
    # the file adds its format version to the metadata; everything else comes back identical
    meta = dict(loaded.meta)
    assert meta.pop("format_version") == 1
    assert meta == json.loads(json.dumps(res.meta))
    assert loaded.completed and loaded.sample_time_s == TS


@pytest.mark.parametrize("arm", ["pelican", "panda"])
def test_a_record_of_any_joint_count_loads_and_exports(arm, tmp_path):
    robot = nnsmc.builtin_robot(arm)
    res = nnsmc.simulate(robot, nnsmc.make_controller("pd", robot), nnsmc.scenario("ptp", robot=robot, duration_s=3.2))
    loaded = nnsmc.Result.load(res.save(tmp_path / arm))       # before: refused as "expected (N, 3)"
    for name in SERIES:
        np.testing.assert_array_equal(getattr(loaded, name), getattr(res, name), err_msg=name)
    table = loaded.to_pandas()
    n = robot.n_joints
    assert sorted(table[table.signal == "q"].component.unique()) == sorted(str(j + 1) for j in range(n))
    q = table[(table.signal == "q") & (table.component == str(n))].value.to_numpy()
    np.testing.assert_array_equal(q, res.q[:, n - 1])
    pytest.importorskip("xarray")
    np.testing.assert_array_equal(loaded.to_xarray()["q"].sel(joint=str(n)).values, res.q[:, n - 1])
    bad = tmp_path / "bad.npz"                 # one joint series of another width is refused
    np.savez(bad, **{name: getattr(res, name) for name in SERIES}, meta=np.array(json.dumps({"format_version": 1})))
    arrays = dict(np.load(bad))
    arrays["tau"] = arrays["tau"][:, :1]
    np.savez(bad, **arrays)
    with pytest.raises(nnsmc.ConfigError, match="series tau has shape"):
        nnsmc.Result.load(bad)


def test_load_rejects_missing_and_foreign_files(tmp_path):
    with pytest.raises(nnsmc.ConfigError, match="no result file"):
        nnsmc.Result.load(tmp_path / "nothing.npz")
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(nnsmc.ConfigError, match="missing"):
        nnsmc.Result.load(tmp_path / "other.npz")


# --- disturbances and aborts -------------------------------------------------------------------

def test_disturbance_changes_the_trajectory(robot):
    base = hold_scenario(duration_s=0.5)
    dist = hold_scenario(duration_s=0.5, disturbances=(nnsmc.Disturbance(0.2, 0.3, (0.0, 80.0, 0.0)),))
    a = nnsmc.simulate(robot, nnsmc.make_controller("pd", robot), base)
    b = nnsmc.simulate(robot, nnsmc.make_controller("pd", robot), dist)
    k = int(round(0.2 / TS))
    np.testing.assert_array_equal(a.q[:k + 1], b.q[:k + 1])   # acts from the sample at 0.2 s on
    assert b.q[k + 1, 1] > a.q[k + 1, 1]                       # pushes joint 2 the positive way
    assert np.max(np.abs(b.q[:, 1] - a.q[:, 1])) > 1e-3
    assert b.tip_error.max() > 10 * a.tip_error.max()
    # the record's tau is the motor torque only; the disturbance is not in it
    assert np.all(np.abs(b.tau) <= robot.torque_limits_Nm)


def _assert_kept_up_to_the_stop(res, scen):
    assert res.meta["status"] == "aborted" and not res.completed
    assert res.meta["message"].startswith("stopped at t = ")
    n = len(res.t)
    assert 1 < n < scen.n_samples
    for name in SERIES:
        assert len(getattr(res, name)) == n, name
    np.testing.assert_allclose(res.t, np.arange(n) * TS)
    assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.tip_error))
    assert np.all(np.isfinite(res.tau[:-1]))   # every sample before the stop was driven


def test_huge_torque_drives_the_arm_out_of_its_limits_and_aborts(robot):
    """Near joint 1's upper limit (2.8 rad) a saturated motor pushes it out within a few cm of tip motion."""
    scen = hold_scenario(q0=(2.75, 0.5, 0.5), duration_s=2.0)
    ctrl = ConstantTorque(robot, [1e9, 0.0, 0.0])
    res = nnsmc.simulate(robot, ctrl, scen)
    _assert_kept_up_to_the_stop(res, scen)
    assert "joint 1" in res.meta["message"] and "limits" in res.meta["message"]
    hi = robot.position_limits_rad[0, 1]
    assert res.q[-1, 0] > hi                    # the last record is the offending state
    assert np.all(res.q[:-1, 0] <= hi)          # everything before was inside
    np.testing.assert_array_equal(res.tau_cmd[:-1, 0], 1e9)
    np.testing.assert_array_equal(res.tau[:-1, 0], robot.torque_limits_Nm[0])  # saturated, not 1e9
    assert ctrl.calls == len(res.t) - 1         # the controller is not asked at the stopping sample


def test_huge_torques_stop_the_run_whatever_the_reason(robot):
    scen = hold_scenario(q0=(0.0, 0.5, 0.5), duration_s=3.0)
    res = nnsmc.simulate(robot, ConstantTorque(robot, [1e12, -1e12, 1e12]), scen)
    _assert_kept_up_to_the_stop(res, scen)
    np.testing.assert_array_equal(res.tau[:-1], np.tile(robot.torque_limits_Nm * [1, -1, 1], (len(res.t) - 1, 1)))
    assert res.t[-1] < 1.0


def test_disturbance_beyond_limits_aborts(robot):
    scen = hold_scenario(q0=(0.0, 0.5, 2.4), duration_s=2.0,
                         disturbances=(nnsmc.Disturbance(0.1, 2.0, (0.0, 0.0, 500.0)),))
    res = nnsmc.simulate(robot, nnsmc.make_controller("pd", robot), scen)
    assert res.meta["status"] == "aborted"
    assert "joint 3" in res.meta["message"]
    assert res.q[-1, 2] > robot.position_limits_rad[2, 1]
    assert res.t[-1] > 0.1


def test_non_finite_torque_aborts_at_that_sample(robot):
    res = nnsmc.simulate(robot, NaNAfter(robot, 5), hold_scenario(duration_s=1.0))
    assert res.meta["status"] == "aborted" and "non-finite" in res.meta["message"]
    assert len(res.t) == 6 and res.t[-1] == pytest.approx(5 * TS)
    assert np.isnan(res.tau_cmd[-1, 1]) and np.all(np.isfinite(res.tau_cmd[:-1]))
    assert np.all(np.isfinite(res.q))


def test_controller_sample_time_must_match(robot):
    ctrl = nnsmc.make_controller("pd", robot, sample_time_s=0.001)
    with pytest.raises(nnsmc.ConfigError, match="sampling time"):
        nnsmc.simulate(robot, ctrl, hold_scenario(duration_s=0.1))


def test_progress_callback(robot):
    calls = []
    nnsmc.simulate(robot, nnsmc.make_controller("pd", robot), hold_scenario(duration_s=0.02),
                   progress=lambda k, n: calls.append((k, n)), engine="python")
    assert calls == [(k, 11) for k in range(1, 11)]
    calls.clear()   # the compiled engine reports once, at the end
    nnsmc.simulate(robot, nnsmc.make_controller("pd", robot), hold_scenario(duration_s=0.02),
                   progress=lambda k, n: calls.append((k, n)), engine="compiled")
    assert calls == [(10, 11)]


def test_initial_payload_is_in_the_plant(robot):
    """A scenario's initial payload acts from t = 0 (the nominal-model PD then sags under it)."""
    light = nnsmc.simulate(robot, nnsmc.make_controller("pd", robot), hold_scenario(duration_s=0.5))
    heavy = nnsmc.simulate(robot, nnsmc.make_controller("pd", robot),
                           hold_scenario(duration_s=0.5, initial_payload=nnsmc.Payload(5.0)))
    assert np.all(heavy.payload_kg == 5.0)
    assert heavy.tip_error[-1] > 10 * light.tip_error[-1] + 1e-3


# --- scenarios ------------------------------------------------------------------------------------

def test_scenario_rejects_unknown_options_and_names():
    with pytest.raises(nnsmc.ConfigError, match="bogus"):
        nnsmc.scenario("ptp", bogus=1)
    with pytest.raises(nnsmc.ConfigError, match="unknown scenario"):
        nnsmc.scenario("no-such-scenario")
    assert {"ptp", "paper"} <= set(nnsmc.scenario_names())


def test_duration_shorter_than_last_event_raises():
    with pytest.raises(nnsmc.ConfigError, match="duration_s"):
        nnsmc.scenario("ptp", duration_s=2.0, payload_time_s=3.0)
    with pytest.raises(nnsmc.ConfigError, match="duration_s"):
        nnsmc.scenario("ptp", duration_s=0.5, move_duration_s=1.0)
    with pytest.raises(nnsmc.ConfigError, match="duration_s"):
        hold_scenario(duration_s=1.0, disturbances=(nnsmc.Disturbance(1.5, 2.0, (1.0, 0.0, 0.0)),))
    with pytest.raises(nnsmc.ConfigError, match="duration_s"):
        nnsmc.scenario("ptp", duration_s=3.0, payload_time_s=3.0)


def test_scenario_phases_and_samples():
    # explicit options: the test does not depend on the paper scenario's defaults
    scen = nnsmc.scenario("paper", first_change_s=4.0, change_interval_s=4.0, n_changes=4, duration_s=20.0)
    assert scen.n_samples == 10001
    labels = [p.label for p in scen.phases]
    assert labels == ["ptp", "load1", "load2", "load3", "load4"]
    assert [p.start_s for p in scen.phases] == [0.0, 4.0, 8.0, 12.0, 16.0]
    assert [p.end_s for p in scen.phases] == [4.0, 8.0, 12.0, 16.0, 20.0]
    masses = [c.payload.mass_kg for c in scen.payload_changes]
    assert masses[1] == masses[3] == 0.0 and masses[0] == masses[2] > 0.0
    default = nnsmc.scenario("paper")
    assert default.n_samples == int(round(default.duration_s / default.sample_time_s)) + 1
    assert default.phases[-1].end_s == default.duration_s


def test_paper_payload_loads_the_most_loaded_motor_to_80_percent(robot):
    """By default (load_torque "total") the arm's own gravity and the payload's together."""
    scen = nnsmc.scenario("paper", robot=robot)
    mass = scen.payload_changes[0].payload.mass_kg
    total = np.abs(nnsmc.gravity_torque(robot.with_payload(mass), np.ones(3)))
    assert np.max(total / robot.torque_limits_Nm) == pytest.approx(0.8, rel=1e-12)


def test_sampled_horizon_reaches_past_the_last_event():
    # BUG (fails at commit b7e93cd, the foundation; passes once fixed):
    # scenarios.py Scenario.__post_init__ (line ~78) checks duration_s > last event, but the run's
    # samples are t_k = k Ts, k < n_samples = round(duration_s / Ts) + 1, so duration_s = 3.001 with a
    # payload change at 3.0 is accepted while the last sample is at 3.000 s: the load phase is empty,
    # its metrics are NaN, and `nnsmc demo --duration 3.001` crashes with a traceback (see test_cli).
    # Fix: validate the sampled horizon, (n_samples - 1) * sample_time_s > last_event, or require
    # duration_s to be a whole number of samples.
    try:
        scen = nnsmc.scenario("ptp", duration_s=3.001, payload_time_s=3.0)
    except nnsmc.ConfigError:
        return
    assert (scen.n_samples - 1) * scen.sample_time_s > 3.0


@pytest.mark.parametrize("name", nnsmc.controller_names())
def test_compiled_and_python_engines_give_the_same_record_bit_for_bit(name):
    """Every registered controller has a compiled step, the kernel its Python step calls."""
    scen = nnsmc.scenario("paper", n_changes=2, duration_s=11.0)
    sensor = nnsmc.SensorConfig(noise_counts=1.5)
    runs = {engine: nnsmc.simulate(ROBOT, nnsmc.make_controller(name, ROBOT, seed=2), scen, sensor=sensor,
                                   seed=3, engine=engine) for engine in ("compiled", "python")}
    assert runs["compiled"].meta["engine"] == "compiled" and runs["python"].meta["engine"] == "python"
    for field in ("q", "qd", "q_meas", "qd_meas", "tau_cmd", "tau", "payload_kg", "tip_error"):
        np.testing.assert_array_equal(getattr(runs["compiled"], field), getattr(runs["python"], field))


def test_compiled_engine_stops_a_diverging_run_with_the_python_engine_message():
    scen = nnsmc.scenario("paper", n_changes=1, duration_s=6.0)
    runs = [nnsmc.simulate(ROBOT, nnsmc.make_controller("cnnsmc", ROBOT, kv=0.01), scen, engine=engine)
            for engine in ("compiled", "python")]
    assert runs[0].meta["status"] == runs[1].meta["status"] == "aborted"
    assert runs[0].meta["message"] == runs[1].meta["message"]
    assert len(runs[0].t) == len(runs[1].t)


def test_compiled_engine_refuses_a_controller_without_a_compiled_step():
    class Zero(nnsmc.Controller):
        name = "zero"
        Options = type(nnsmc.make_controller("pd").options)

        def _reset(self):
            pass

        def _step(self, q, qd, q_ref, qd_ref, qdd_ref):
            return np.zeros(3)

    ctrl = Zero(ROBOT, Zero.Options())
    with pytest.raises(nnsmc.ConfigError, match="compiled engine"):
        nnsmc.simulate(ROBOT, ctrl, nnsmc.scenario("hold"), engine="compiled")
    assert nnsmc.simulate(ROBOT, ctrl, nnsmc.scenario("hold")).meta["engine"] == "python"


def test_a_compiled_step_of_a_kind_no_loop_knows_is_refused_before_any_loop_starts(robot):
    """The compiled loops' dispatcher knows the built-in kinds only: another used to run the PD law."""
    class UnknownKind(ConstantTorque):
        name = "unknown-kind-test"

        def compiled(self):
            return 99, np.zeros(1), np.zeros(4), robot.arrays

    controller = UnknownKind(robot, np.zeros(3))
    for engine in ("auto", "compiled", "python"):
        with pytest.raises(nnsmc.ConfigError, match="'unknown-kind-test': compiled\\(\\) gives kind 99, which no "
                                                    "compiled loop runs"):
            nnsmc.simulate(robot, controller, hold_scenario(duration_s=0.1), engine=engine)
    assert controller.calls == 0


def test_the_python_loop_refuses_a_torque_command_of_the_wrong_shape(robot):
    from nnsmc.sim.simulation import SampleLoop

    loop = SampleLoop(robot, hold_scenario(duration_s=0.1), nnsmc.AnalyticPlant(robot), nnsmc.SensorConfig(), 0, 0.25)
    assert loop.sense()
    with pytest.raises(nnsmc.ConfigError, match=r"the torque command must have shape \(3,\), got \(2,\)"):
        loop.act(np.zeros(2))
    assert loop.act(np.zeros(3)) and loop.k == 1


def test_the_python_loop_takes_a_torque_command_of_any_array_form(robot):
    """act calls the compiled plant's machine code without Numba's type checks (_jit.entry): a strided,
    integer or list command is converted first, and steps as the same float64 torques."""
    from nnsmc.sim.simulation import SampleLoop

    tau = np.array([30, -20, 10])
    records = []
    for form in (tau.astype(np.float64), np.repeat(tau, 2)[::2].astype(np.float64), tau, tau.tolist()):
        loop = SampleLoop(robot, hold_scenario(duration_s=0.1), nnsmc.AnalyticPlant(robot), nnsmc.SensorConfig(), 0,
                          0.25)
        assert loop.sense() and loop.act(form) and loop.act(form)
        records.append(loop.run.record[:, :3].copy())
    for record in records[1:]:
        np.testing.assert_array_equal(record, records[0])
