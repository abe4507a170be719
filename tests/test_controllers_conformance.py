"""Every registered controller honours the contract of controllers/base.py.

Parameterized over nnsmc.controller_names() at collection time, so controllers registered later are
checked automatically.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from _helpers import hold_scenario

import nnsmc
from nnsmc.controllers._nnsmc_kernel import P_ACCEL_GAIN
from nnsmc.sampling import DEFAULT_SAMPLE_TIME_S

NAMES = nnsmc.controller_names()
# A divergence guard, not a performance test: a 1 s hold from rest at the reference must finish inside the
# joint limits, below the speed limits and within 30 cm of the target (the simplified NN controllers,
# Mhat = I, legitimately sag by 10-20 cm while they learn gravity; performance is tested per controller).
HOLD_TIP_BOUND_M = 0.3


def _measurements(n=25, seed=123):
    """A made-up but plausible sequence of (q, qd, q_ref, qd_ref, qdd_ref) near a slow motion."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DEFAULT_SAMPLE_TIME_S
    q_ref = np.array([0.3, 0.6, 1.2]) + 0.2 * np.sin(np.outer(t, [3.0, 2.0, 4.0]))
    qd_ref = 0.2 * np.array([3.0, 2.0, 4.0]) * np.cos(np.outer(t, [3.0, 2.0, 4.0]))
    qdd_ref = -0.2 * np.array([9.0, 4.0, 16.0]) * np.sin(np.outer(t, [3.0, 2.0, 4.0]))
    q = q_ref + rng.normal(0.0, 1e-3, q_ref.shape)
    qd = qd_ref + rng.normal(0.0, 1e-2, qd_ref.shape)
    return [tuple(np.ascontiguousarray(x[k]) for x in (q, qd, q_ref, qd_ref, qdd_ref)) for k in range(n)]


def _run(ctrl, samples):
    return np.array([ctrl.step(*(x.copy() for x in s)) for s in samples])


def test_the_baseline_and_at_least_one_controller_are_registered():
    assert "pd" in NAMES
    assert len(NAMES) == len(set(NAMES))


@pytest.mark.parametrize("name", NAMES)
def test_defaults_build_and_declare_sample_time(name):
    ctrl = nnsmc.make_controller(name)
    assert isinstance(ctrl, nnsmc.Controller)
    assert ctrl.name == name
    assert isinstance(ctrl.sample_time_s, float) and ctrl.sample_time_s == DEFAULT_SAMPLE_TIME_S
    described = ctrl.describe()
    assert described["name"] == name
    json.dumps(described, allow_nan=False)   # goes into the result file's JSON metadata
    faster = nnsmc.make_controller(name, sample_time_s=0.001)
    assert faster.sample_time_s == 0.001


@pytest.mark.parametrize("name", NAMES)
def test_reset_then_step_returns_finite_float64_3(name, robot):
    ctrl = nnsmc.make_controller(name, robot, seed=0)
    ctrl.reset()
    samples = _measurements()
    inputs = [tuple(x.copy() for x in s) for s in samples]
    for s, before in zip(samples, inputs):
        tau = ctrl.step(*s)
        assert isinstance(tau, np.ndarray)
        assert tau.dtype == np.float64 and tau.shape == (3,)
        assert np.all(np.isfinite(tau))
        for x, y in zip(s, before):
            np.testing.assert_array_equal(x, y)   # the controller does not modify its inputs


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_same_outputs_and_reset_restores(name, robot):
    samples = _measurements()
    a = nnsmc.make_controller(name, robot, seed=5)
    b = nnsmc.make_controller(name, robot, seed=5)
    out_a = _run(a, samples)
    np.testing.assert_array_equal(out_a, _run(b, samples))
    a.reset()
    np.testing.assert_array_equal(_run(a, samples), out_a)


@pytest.mark.parametrize("name", NAMES)
def test_unknown_option_raises(name):
    with pytest.raises(nnsmc.ConfigError, match="definitely_not_an_option"):
        nnsmc.make_controller(name, definitely_not_an_option=1)


@pytest.mark.parametrize("name", NAMES)
def test_bad_seed_raises(name):
    with pytest.raises(nnsmc.ConfigError, match="seed"):
        nnsmc.make_controller(name, seed=-1)


def test_unknown_controller_raises():
    with pytest.raises(nnsmc.ConfigError, match="unknown controller"):
        nnsmc.make_controller("no-such-controller")


@pytest.mark.parametrize("name", NAMES)
def test_short_closed_loop_hold_stays_bounded(name, robot):
    scen = hold_scenario(q0=(0.3, 0.6, 1.2), duration_s=1.0)
    res = nnsmc.simulate(robot, nnsmc.make_controller(name, robot), scen)
    assert res.completed, res.meta["message"]
    assert len(res.t) == scen.n_samples
    assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.tau_cmd))
    assert np.all(np.abs(res.qd) <= robot.speed_limits_rad_s)
    assert np.max(res.tip_error) < HOLD_TIP_BOUND_M, f"{name}: tip error up to {np.max(res.tip_error):.3g} m"
    assert res.meta["controller"]["name"] == name


@pytest.mark.parametrize("name", NAMES)
def test_the_nominal_period_given_by_set_period_changes_nothing(name):
    """A real-time run passes the measured period every step: the nominal one gives the nominal law."""
    samples = _measurements()
    plain = _run(nnsmc.make_controller(name, seed=2), samples)
    told = nnsmc.make_controller(name, seed=2)
    told.set_period(told.sample_time_s)
    np.testing.assert_array_equal(_run(told, samples), plain)


@pytest.mark.parametrize("name", [n for n in NAMES if n.endswith("nnsmc")])
def test_a_measured_period_reaches_the_compiled_step_as_it_reaches_the_reference(name):
    fast, reference = nnsmc.make_controller(name, seed=4), nnsmc.make_controller(name, seed=4)
    for ctrl in (fast, reference):
        ctrl.set_period(1.3 * ctrl.sample_time_s)
    samples = _measurements()
    got = _run(fast, samples)
    want = np.array([reference.reference_step(*(x.copy() for x in s)) for s in samples])
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    nominal = _run(nnsmc.make_controller(name, seed=4), samples)
    assert not np.allclose(got, nominal, rtol=1e-12, atol=0)     # the period does enter the law


@pytest.mark.parametrize("name", NAMES)
def test_telling_the_command_as_the_applied_torque_changes_nothing(name):
    """A plant whose limits did not change the command (the Franka driver tells only when they did)."""
    samples = _measurements()
    plain = _run(nnsmc.make_controller(name, seed=2), samples)
    told = nnsmc.make_controller(name, seed=2)
    got = []
    for s in samples:
        got.append(told.step(*(x.copy() for x in s)))
        told.set_applied_torque(got[-1].copy())
    np.testing.assert_array_equal(np.array(got), plain)


@pytest.mark.parametrize("name", [n for n in NAMES if n.endswith("nnsmc")])
def test_an_applied_torque_reaches_the_compiled_step_as_it_reaches_the_reference(name):
    """The torque held back (here: a rate limit of 0.5 N m a sample) enters the learning signal as
    the acceleration Mhat^-1 (applied - command), low-passed as the acceleration estimate is."""
    fast, reference = nnsmc.make_controller(name, seed=4), nnsmc.make_controller(name, seed=4)
    samples = _measurements()
    got, want, last = [], [], np.zeros(3)
    for s in samples:
        got.append(fast.step(*(x.copy() for x in s)))
        want.append(reference.reference_step(*(x.copy() for x in s)))
        applied = np.clip(got[-1], last - 0.5, last + 0.5)
        for ctrl in (fast, reference):
            ctrl.set_applied_torque(applied)
        last = applied
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    assert not np.allclose(got, _run(nnsmc.make_controller(name, seed=4), samples), rtol=1e-12, atol=0)


def test_the_torque_not_applied_enters_the_learning_signal_through_the_nominal_inertia():
    ctrl, twin = nnsmc.make_controller("cnnsmc", seed=1), nnsmc.make_controller("cnnsmc", seed=1)
    first, second = _measurements(2)
    tau = [c.step(*(x.copy() for x in first)) for c in (ctrl, twin)][0]
    missing = np.array([2.0, -1.0, 0.5])
    ctrl.set_applied_torque(tau + missing)
    for c in (ctrl, twin):
        c.step(*(x.copy() for x in second))
    signal = lambda c: c._filter[7:10]       # noqa: E731  (D sigma + sigma_dot, after 2 n + 1 entries)
    np.testing.assert_allclose(signal(twin) - signal(ctrl),
                               twin.kv * ctrl.par[P_ACCEL_GAIN] * np.linalg.solve(ctrl.m_hat, missing),
                               rtol=1e-9, atol=1e-12)
