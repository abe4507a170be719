"""Every registered controller on arms of 2 and 7 joints: built with the default-gain rule
(controllers/gain_rule.py), steps of the right shape, short closed-loop runs, the compiled loop
against the Python loop (also on 1 and 4 joints), the compiled NNSMC step against the NumPy
reference, per-joint options of the wrong length refused."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from _helpers import planar_arm, seven_joint_chain

import nnsmc
from nnsmc.controllers import gain_rule
from nnsmc.controllers.pd import TUNED_3
from nnsmc.model.robots import random_chain

pytestmark = pytest.mark.slow  # every controller on arms of 1 to 7 joints, compiled loops for each

ROBOTS = {2: planar_arm(), 7: seven_joint_chain()}
LOOP_ROBOTS = {1: random_chain(1), **ROBOTS, 4: random_chain(4)}   # the joint counts of test_chains.py too
BUILT_IN = ("pd", "cnnsmc", "dnnsmc", "scnnsmc", "sdnnsmc", "ctc", "smc", "adaptive")
NN = ("cnnsmc", "dnnsmc", "scnnsmc", "sdnnsmc")
# the controllers whose rule gains hold the arm in the run below (the others: docs/CONTROLLERS.md)
HOLDS = {2: BUILT_IN, 7: tuple(name for name in BUILT_IN if name != "dnnsmc")}
PER_JOINT = {"pd": "kp", "ctc": "kd", "smc": "lam", "adaptive": "kv", "cnnsmc": "eta", "dnnsmc": "d",
             "scnnsmc": "kp", "sdnnsmc": "kv"}


def _inputs(robot: nnsmc.Robot, seed: int, n_steps: int):
    rng = np.random.default_rng(seed)
    n = robot.n_joints
    mid = robot.position_limits_rad.mean(axis=1)
    for _ in range(n_steps):
        yield (mid + rng.uniform(-0.3, 0.3, n), rng.uniform(-1, 1, n), mid + rng.uniform(-0.3, 0.3, n),
               rng.uniform(-1, 1, n), rng.uniform(-5, 5, n))


def _move(robot: nnsmc.Robot) -> nnsmc.Scenario:
    """From the middle of the position limits, each joint 0.3 rad up or down over 1 s, held 0.5 s."""
    mid = robot.position_limits_rad.mean(axis=1)
    goal = mid + 0.3 * (-1.0) ** np.arange(robot.n_joints)
    return nnsmc.Scenario(name="move", duration_s=1.5,
                          trajectory=nnsmc.Trajectory(tuple(mid), (nnsmc.PTPMove(0.0, 1.0, tuple(goal)),)))


def test_every_built_in_controller_is_tested():
    assert set(BUILT_IN) <= set(nnsmc.controller_names())


@pytest.mark.parametrize("n", ROBOTS)
@pytest.mark.parametrize("name", BUILT_IN)
def test_builds_and_steps_with_n_torques(name, n):
    robot = ROBOTS[n]
    ctrl = nnsmc.make_controller(name, robot, seed=3)
    taus = [ctrl.step(*x) for x in _inputs(robot, 1, 5)]
    assert all(t.shape == (n,) and np.all(np.isfinite(t)) for t in taus)
    assert any(np.any(t != 0.0) for t in taus)
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.step(*next(_inputs(robot, 1, 1))), taus[0])    # reset: the same state
    described = ctrl.describe()["options"]
    assert len(described[PER_JOINT[name]]) == n


@pytest.mark.parametrize("n", ROBOTS)
@pytest.mark.parametrize("name", BUILT_IN)
def test_short_run_holds_the_arm_near_its_reference(name, n):
    robot = ROBOTS[n]
    res = nnsmc.simulate(robot, nnsmc.make_controller(name, robot), _move(robot))
    assert res.q.shape[1] == n and res.tau.shape[1] == n
    if name in HOLDS[n]:
        assert res.meta["status"] == "completed", res.meta.get("message")
        assert np.abs(res.q - res.q_ref).max() < 0.2
        assert np.abs(res.q[-1] - res.q_ref[-1]).max() < 0.1


@pytest.mark.parametrize("n", ROBOTS)
@pytest.mark.parametrize("name", NN)
def test_compiled_step_equals_the_numpy_reference(name, n):
    robot = ROBOTS[n]
    compiled = nnsmc.make_controller(name, robot, seed=2)
    reference = nnsmc.make_controller(name, robot, seed=2)
    assert compiled.w_hidden.shape[0] == (1 if name in ("cnnsmc", "scnnsmc") else n)
    assert compiled.w_out.shape[1] == (2 * n if name in ("cnnsmc", "scnnsmc") else 2)
    for x in _inputs(robot, 5, 30):
        u = compiled.step(*x)
        u_ref = reference.reference_step(*x)
        np.testing.assert_allclose(u, u_ref, rtol=1e-9, atol=1e-9 * np.abs(u_ref).max())
    # to the state's own scale: 30 learning steps on random inputs amplify the two implementations'
    # rounding (SCNNSMC's 7-joint rates M_jj / mu apart: from 1e-19 to 2e-12 of the largest entry)
    np.testing.assert_allclose(compiled.state, reference.state, rtol=1e-9,
                               atol=1e-10 * max(1.0, np.abs(reference.state).max()))
    assert compiled.m_hat.shape == (n, n)


@pytest.mark.parametrize("name", BUILT_IN)
def test_options_of_the_wrong_length_are_refused_by_name(name):
    option = PER_JOINT[name]
    with pytest.raises(nnsmc.ConfigError, match=rf"{option} must have 7 elements \(one per joint of the arm\), got 3"):
        nnsmc.make_controller(name, ROBOTS[7], **{option: (1.0, 2.0, 3.0)})


def test_paper_presets_on_another_arm_need_the_gains():
    with pytest.raises(nnsmc.ConfigError,
                       match=r"preset 'paper' holds the paper's gains of a 3-joint arm.*preset 'tuned'"):
        nnsmc.make_controller("cnnsmc", ROBOTS[7], preset="paper")
    gains = {"kp": 5.0, "kv": 1.0, "d": 20.0, "eta": 1e-6}
    ctrl = nnsmc.make_controller("cnnsmc", ROBOTS[7], preset="paper", **gains)
    assert ctrl.options.kp == (5.0,) * 7 and ctrl.options.learning_order == "learn_first"


def test_the_arms_of_the_presets_keep_them_and_any_other_takes_the_rule():
    for robot in (nnsmc.default_robot(), nnsmc.model.robots.builtin_robot("puma560")):
        assert nnsmc.make_controller("pd", robot).options.kp == TUNED_3["kp"]
        assert nnsmc.make_controller("cnnsmc", robot).options.nominal_inertia == "constant"
    assert nnsmc.make_controller("cnnsmc").options.nominal_pose_rad == (0.5, 0.5, 0.5)
    other = replace(nnsmc.default_robot(), name="custom")      # a 3-joint arm the presets were not tuned on
    assert nnsmc.make_controller("pd", other).options.kp == gain_rule.pd_gains(other, 0.002)["kp"]
    assert nnsmc.make_controller("cnnsmc", other).options.kp == tuple(gain_rule.bandwidth(other, 0.002) / 2.0)
    assert nnsmc.make_controller("cnnsmc", other, preset="paper").options.kp == (100.0, 100.0, 100.0)


def test_the_rule_takes_the_input_matrix_from_the_model_and_slows_learning_by_the_coupling():
    robot = ROBOTS[7]
    m = gain_rule.nominal_inertia(robot)
    assert gain_rule.coupling(robot, centralized=True, simplified=False) == pytest.approx(1.0, rel=1e-9)
    for name in ("cnnsmc", "dnnsmc"):           # the planar arm's inertia varies little: the paper's constant
        assert gain_rule.coupling(ROBOTS[2], centralized=name == "cnnsmc", simplified=False,
                                  nominal_inertia="constant") <= gain_rule.KAPPA_CONSTANT
        assert nnsmc.make_controller(name, ROBOTS[2]).options.nominal_inertia == "constant"
    for name in NN:
        centralized, simplified = name in ("cnnsmc", "scnnsmc"), name.startswith("s")
        options = nnsmc.make_controller(name, robot).options
        kappa = gain_rule.coupling(robot, centralized=centralized, simplified=simplified)
        if simplified:
            assert options.identity_inertia == m.min()
            np.testing.assert_allclose(options.d, 2.0 * np.array(options.kp) * 2.0 * m / m.min(), rtol=1e-12)
        else:                                    # this chain's constant kappa is above KAPPA_CONSTANT
            assert options.nominal_inertia == "configuration"
            if not centralized:
                assert kappa > 1.5             # the diagonal misses the coupling of this chain
        tuned = nnsmc.make_controller(name).options
        signal = gain_rule.learning_signal(tuned.kp, tuned.kv, tuned.d, tuned.eta)
        per_inertia = m / m.min() if name in gain_rule.RATE_PER_INERTIA else 1.0
        np.testing.assert_allclose(options.eta, gain_rule.ETA_FRACTION[name] * signal * per_inertia / (
            kappa ** gain_rule.KAPPA_POWER[name] * np.hypot(options.kp, options.kv) * np.array(options.kp)
            * np.array(options.d)), rtol=1e-12)


def test_the_rule_reproduces_the_3_joint_bandwidths_and_places_critical_poles():
    w = gain_rule.bandwidth(nnsmc.default_robot(), 0.002)
    np.testing.assert_allclose(w, [28.67, 23.42, 49.03], atol=0.01)
    robot = ROBOTS[7]
    assert gain_rule.bandwidth(robot, 0.002).max() == pytest.approx(gain_rule.W_TS / 0.002)
    m = gain_rule.nominal_inertia(robot)
    pd = nnsmc.make_controller("pd", robot).options
    np.testing.assert_allclose(np.square(pd.kd), 4.0 * m * np.array(pd.kp), rtol=1e-12)   # zeta = 1
    ctc = nnsmc.make_controller("ctc", robot).options
    np.testing.assert_allclose(np.square(ctc.kd), 4.0 * np.array(ctc.kp), rtol=1e-12)
    adaptive = nnsmc.make_controller("adaptive", robot).options      # Kv r: stiffness kv lam, damping kv
    np.testing.assert_allclose(np.square(adaptive.kv), 4.0 * m * np.multiply(adaptive.kv, adaptive.lam), rtol=1e-12)


@pytest.mark.parametrize("n", ROBOTS)
@pytest.mark.parametrize("name", (*NN, "adaptive"))
def test_memory_estimate_is_the_allocation(name, n):
    ctrl = nnsmc.make_controller(name, ROBOTS[n])
    allocated = 16.0 * ctrl.mem.size if name in NN else 8.0 * (ctrl.mem.size + ctrl.par.size)   # NN: NumPy's views too
    assert type(ctrl).memory_bytes(ctrl.options, n) == allocated


@pytest.mark.parametrize("n", LOOP_ROBOTS)
@pytest.mark.parametrize("name", BUILT_IN)
def test_compiled_loop_equals_the_python_loop(name, n):
    """The compiled closed loop passes the controller rows of n joints (compiled_loop.py) and calls the kernel
    the controller's Python step calls: the Python loop's record, bit for bit, where it stops too."""
    robot = LOOP_ROBOTS[n]
    runs = {engine: nnsmc.simulate(robot, nnsmc.make_controller(name, robot), _move(robot), engine=engine)
            for engine in ("compiled", "python")}
    assert runs["compiled"].meta["engine"] == "compiled"
    assert runs["compiled"].meta["message"] == runs["python"].meta["message"]
    if name in HOLDS.get(n, ()):
        assert runs["compiled"].meta["status"] == "completed"
    for field in ("q", "qd", "q_meas", "qd_meas", "tau_cmd", "tau"):
        np.testing.assert_array_equal(getattr(runs["compiled"], field), getattr(runs["python"], field), err_msg=field)
