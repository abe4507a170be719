"""The on-line learning of the neural-network controllers (Eq. 14, 23-24, 33-34)."""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import learning_gradient

import nnsmc

NN_CONTROLLERS = ("cnnsmc", "dnnsmc", "scnnsmc", "sdnnsmc")


def _frozen_state(seed: int):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1, 1, 3)
    qd = rng.uniform(-2, 2, 3)
    q_ref = q + rng.uniform(-0.05, 0.05, 3)
    signal = rng.uniform(-5, 5, 3)          # D sigma + sigma_dot measured at the current weights
    return q, qd, q_ref, signal


@pytest.mark.parametrize("name", NN_CONTROLLERS)
@pytest.mark.parametrize("activation", ["linear", "tanh"])
def test_learning_step_is_gradient_descent_on_the_learning_signal(name, activation):
    eta = 1e-7
    ctrl = nnsmc.make_controller(name, seed=3, eta=(eta, eta, eta), output_activation=activation,
                                 output_scale=50.0)
    q, qd, q_ref, signal = _frozen_state(1)
    p, n0_p, n0_v = ctrl.estimate(q, qd, q_ref)
    w_hidden0, w_out0 = ctrl.w_hidden.copy(), ctrl.w_out.copy()
    nnsmc.controllers.nn.learn(ctrl.w_hidden, ctrl.w_out, p, ctrl.output_deltas(signal))
    step_hidden = ctrl.w_hidden - w_hidden0
    step_out = ctrl.w_out - w_out0

    for step, which in ((step_out, "out"), (step_hidden, "hidden")):
        grad = learning_gradient(ctrl, which, w_hidden0, w_out0, (q, qd, q_ref), n0_p, n0_v, signal)
        np.testing.assert_allclose(step, -eta * grad, rtol=1e-5, atol=1e-9 * eta * np.abs(grad).max(),
                                   err_msg=f"{which} layer of {name}")
        assert np.abs(step).max() > 0


def test_decentralized_networks_are_independent():
    ctrl = nnsmc.make_controller("dnnsmc", seed=0)
    q, qd, q_ref, _ = _frozen_state(2)
    _, n_p, n_v = ctrl.estimate(q, qd, q_ref)
    q2 = q.copy()
    q2[0] += 0.3                        # joint 1's input changes: joints 2 and 3 must not notice
    _, m_p, m_v = ctrl.estimate(q2, qd, q_ref)
    assert m_p[0] != n_p[0] and m_v[0] != n_v[0]
    np.testing.assert_array_equal(m_p[1:], n_p[1:])
    np.testing.assert_array_equal(m_v[1:], n_v[1:])


def test_initial_weights_are_uniform_in_the_init_range_and_seeded():
    a = nnsmc.make_controller("cnnsmc", seed=7)
    b = nnsmc.make_controller("cnnsmc", seed=7)
    c = nnsmc.make_controller("cnnsmc", seed=8)
    assert a.w_hidden.shape == (1, 60, 10) and a.w_out.shape == (1, 6, 61)
    np.testing.assert_array_equal(a.w_out, b.w_out)
    assert not np.array_equal(a.w_out, c.w_out)
    assert np.abs(a.w_hidden).max() <= 1.0 and np.abs(a.w_hidden).max() > 0.95
    d = nnsmc.make_controller("dnnsmc", seed=7)
    assert d.w_hidden.shape == (3, 5, 4) and d.w_out.shape == (3, 2, 6)


def test_simplified_controllers_use_no_plant_parameter():
    heavy = nnsmc.default_robot().with_payload(20.0)
    for name in ("scnnsmc", "sdnnsmc"):
        np.testing.assert_array_equal(nnsmc.make_controller(name).m_hat, np.eye(3))
        np.testing.assert_array_equal(nnsmc.make_controller(name, heavy).m_hat, np.eye(3))
    full = nnsmc.make_controller("cnnsmc").m_hat
    np.testing.assert_allclose(full, nnsmc.mass_matrix(nnsmc.default_robot(), [0.5, 0.5, 0.5]))
    np.testing.assert_allclose(nnsmc.make_controller("dnnsmc").m_hat, np.diag(np.diag(full)))


def test_learning_removes_a_constant_load_error_that_frozen_weights_cannot():
    robot = nnsmc.default_robot()
    scen = nnsmc.scenario("hold", q_rad=1.0, payload_kg=4.0, duration_s=5.0)
    final = {}
    for learning in (True, False):
        ctrl = nnsmc.make_controller("cnnsmc", robot, seed=0, learning=learning)
        res = nnsmc.simulate(robot, ctrl, scen)
        final[learning] = (res.completed, float(np.mean(res.tip_error[-250:])))
    assert final[True][0] and final[True][1] < 1e-4      # below the paper's 0.1 mm aim
    # frozen weights: the error stays more than ten times larger, or the arm sags until the run stops
    assert not final[False][0] or final[False][1] > 1e-3


def test_same_seed_same_run_bit_for_bit():
    robot = nnsmc.default_robot()
    scen = nnsmc.scenario("ptp", duration_s=1.5, payload_time_s=1.2)
    runs = [nnsmc.simulate(robot, nnsmc.make_controller("dnnsmc", robot, seed=5), scen) for _ in range(2)]
    np.testing.assert_array_equal(runs[0].tau_cmd, runs[1].tau_cmd)
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    other = nnsmc.simulate(robot, nnsmc.make_controller("dnnsmc", robot, seed=6), scen)
    assert not np.array_equal(other.tau_cmd, runs[0].tau_cmd)


@pytest.mark.parametrize("bad, match", [
    ({"kp": (1.0, 2.0)}, "kp must have 3 elements"),
    ({"kv": (1.0, -2.0, 3.0)}, "kv must be > 0"),
    ({"eta": 0.0}, "eta must be > 0"),
    ({"preset": "fast"}, "preset must be one of"),
    ({"hidden": 0}, "hidden must be an integer >= 1"),
    ({"output_activation": "relu"}, "output_activation must be one of"),
    ({"learning_rate": 1e-6}, r"unknown option\(s\) \['learning_rate'\]"),
])
def test_bad_options_are_named(bad, match):
    with pytest.raises(nnsmc.ConfigError, match=match):
        nnsmc.make_controller("cnnsmc", **bad)


def test_paper_preset_holds_the_published_gains():
    c = nnsmc.make_controller("cnnsmc", preset="paper")
    assert c.options.eta == (1e-8,) * 3 and c.options.d == (20.0, 30.0, 30.0) and c.options.hidden == 60
    d = nnsmc.make_controller("dnnsmc", preset="paper")
    assert d.options.eta == (4e-7, 6e-6, 6e-6) and d.options.kp == (115.0, 150.0, 180.0)
    assert d.options.kv == (25.0, 40.0, 20.0) and d.options.d == (15.0, 23.0, 20.0)


@pytest.mark.parametrize("name", NN_CONTROLLERS)
def test_compiled_step_equals_the_numpy_reference_in_closed_loop(name):
    """The compiled kernel and nn.py compute the same law; sums run in another order, so they agree
    to rounding, which the closed loop amplifies (docs/PERFORMANCE.md): compared over the PTP move."""
    robot = nnsmc.default_robot()
    scen = nnsmc.scenario("ptp", duration_s=2.0, payload_time_s=1.5)
    compiled = nnsmc.make_controller(name, robot, seed=4)
    reference = nnsmc.make_controller(name, robot, seed=4)
    reference.step = reference.reference_step
    a = nnsmc.simulate(robot, compiled, scen, sensor=nnsmc.SensorConfig(mode="ideal"))
    b = nnsmc.simulate(robot, reference, scen, sensor=nnsmc.SensorConfig(mode="ideal"))
    scale = np.abs(b.tau_cmd).max()
    assert np.abs(a.tau_cmd - b.tau_cmd).max() <= 1e-12 * scale
    assert np.abs(a.q - b.q).max() <= 1e-12
    np.testing.assert_allclose(compiled.state, reference.state, rtol=0, atol=1e-12 * np.abs(reference.state).max())


def test_compiled_step_equals_the_reference_over_a_whole_paper_run():
    robot = nnsmc.default_robot()
    compiled = nnsmc.make_controller("dnnsmc", robot)
    reference = nnsmc.make_controller("dnnsmc", robot)
    reference.step = reference.reference_step
    a = nnsmc.simulate(robot, compiled, nnsmc.scenario("paper"))
    b = nnsmc.simulate(robot, reference, nnsmc.scenario("paper"))
    assert np.abs(a.tau_cmd - b.tau_cmd).max() <= 1e-12 * np.abs(b.tau_cmd).max()
    assert np.abs(a.q - b.q).max() <= 1e-9
