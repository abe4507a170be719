"""The reading options of the four controllers (docs/CONTROLLERS.md): output scaling per block, input
normalisation, the order of learning and control, the acceleration estimate, the input matrix (a
configuration nominal inertia, the simplified laws' identity unit); each option's effect, and options
without effect refused."""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import learning_gradient

import nnsmc
from nnsmc.controllers import _nnsmc_kernel as k

NN_CONTROLLERS = ("cnnsmc", "dnnsmc", "scnnsmc", "sdnnsmc")


def _inputs(seed: int, n: int = 1):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1, 1, (n, 3))
    return (q, rng.uniform(-2, 2, (n, 3)), q + rng.uniform(-0.05, 0.05, (n, 3)),
            rng.uniform(-1, 1, (n, 3)), rng.uniform(-3, 3, (n, 3)))


@pytest.mark.parametrize("name", ["cnnsmc", "sdnnsmc"])
@pytest.mark.parametrize("order", ["control_first", "learn_first"])
@pytest.mark.parametrize("path", ["compiled", "reference"])
def test_one_control_period_learns_by_the_gradient_of_the_learning_signal(name, order, path):
    """A whole step (compiled kernel or NumPy reference), in either order, moves the weights by
    -eta dE/dw, checked against finite differences, with per-block scales and normalised inputs."""
    eta = 1e-7
    ctrl = nnsmc.make_controller(name, seed=2, eta=eta, hidden=7, learning_order=order,
                                 output_scale=(3.0, 40.0), input_scale=(1.0, 2.0, 0.1))
    q, qd, q_ref, qd_ref, qdd_ref = (a[0] for a in _inputs(5))
    _, n0_p, n0_v = ctrl.estimate(q, qd, q_ref)
    w_hidden0, w_out0 = ctrl.w_hidden.copy(), ctrl.w_out.copy()
    (ctrl.step if path == "compiled" else ctrl.reference_step)(q, qd, q_ref, qd_ref, qdd_ref)
    signal = ctrl._filter[7:10].copy()          # D sigma + sigma_dot of this sample
    for step, which in ((ctrl.w_out - w_out0, "out"), (ctrl.w_hidden - w_hidden0, "hidden")):
        grad = learning_gradient(ctrl, which, w_hidden0, w_out0, (q, qd, q_ref), n0_p, n0_v, signal)
        np.testing.assert_allclose(step, -eta * grad, rtol=1e-5, atol=1e-9 * eta * np.abs(grad).max(),
                                   err_msg=f"{which} layer")
        assert np.abs(step).max() > 0


@pytest.mark.parametrize("name", NN_CONTROLLERS)
@pytest.mark.parametrize("activation", ["linear", "tanh"])
def test_scaling_a_block_changes_exactly_that_blocks_outputs_and_output_learning(name, activation):
    q, qd, q_ref, _, _ = (a[0] for a in _inputs(3))
    signal = np.array([2.0, -1.0, 0.5])
    steps, outputs = {}, {}
    for s_v in (1.0, 7.0):
        ctrl = nnsmc.make_controller(name, seed=1, output_activation=activation, output_scale=(2.0, s_v))
        p, n_p, n_v = ctrl.estimate(q, qd, q_ref)
        outputs[s_v] = (n_p, n_v)
        w_out0 = ctrl.w_out.copy()
        nnsmc.controllers.nn.learn(ctrl.w_hidden, ctrl.w_out, p, ctrl.output_deltas(signal))
        steps[s_v] = ctrl.w_out - w_out0
    n = 3 if name in ("cnnsmc", "scnnsmc") else 1           # joints per block: position rows [:n]
    np.testing.assert_array_equal(outputs[7.0][0], outputs[1.0][0])
    np.testing.assert_allclose(outputs[7.0][1], 7.0 * outputs[1.0][1], rtol=1e-14)
    np.testing.assert_array_equal(steps[7.0][:, :n], steps[1.0][:, :n])
    # dN/dnet has s_v; rtol: w1 - w0 cancels
    np.testing.assert_allclose(steps[7.0][:, n:], 7.0 * steps[1.0][:, n:], rtol=1e-9)


@pytest.mark.parametrize("name", NN_CONTROLLERS)
def test_the_two_learning_orders_differ_by_one_sample_of_adaptation(name):
    """Fed the same measurements, both orders learn the same weights; learn-first computes sample k's
    torque with the weights that control-first reaches one sample later (after learning sample k)."""
    options = dict(seed=4, output_scale=(5.0, 50.0), eta=2e-6)
    first = nnsmc.make_controller(name, learning_order="learn_first", **options)
    after = nnsmc.make_controller(name, learning_order="control_first", **options)
    for q, qd, q_ref, qd_ref, qdd_ref in zip(*_inputs(8, n=30)):
        u_first = first.step(q, qd, q_ref, qd_ref, qdd_ref)
        u_after = after.step(q, qd, q_ref, qd_ref, qdd_ref)
        learned = slice(k.N_PAR, None)                          # weights and filter (parameters differ)
        np.testing.assert_allclose(first.state[learned], after.state[learned], rtol=0,
                                   atol=1e-13 * np.abs(after.state[learned]).max())
        _, n_p, n_v = after.estimate(q, qd, q_ref)            # the weights after learning sample k
        sigma = after.kp * (q - q_ref) + after.kv * (qd - qd_ref)
        v = after.kp * (n_p - qd_ref) + after.kv * (n_v - qdd_ref) + after.d * sigma
        np.testing.assert_allclose(u_first, -after.m_hat @ (v / after.kv), rtol=1e-9, atol=1e-9)
    assert not np.allclose(u_first, u_after)


@pytest.mark.parametrize("order", ["control_first", "learn_first"])
def test_compiled_step_equals_the_reference_under_the_paper_reading(order):
    robot = nnsmc.default_robot()
    scen = nnsmc.scenario("ptp", duration_s=1.5, payload_time_s=1.2)
    opts = dict(preset="paper", learning_order=order)
    compiled = nnsmc.make_controller("dnnsmc", robot, seed=3, **opts)
    reference = nnsmc.make_controller("dnnsmc", robot, seed=3, **opts)
    reference.step = reference.reference_step
    a = nnsmc.simulate(robot, compiled, scen, sensor=nnsmc.SensorConfig(mode="ideal"))
    b = nnsmc.simulate(robot, reference, scen, sensor=nnsmc.SensorConfig(mode="ideal"))
    assert np.abs(a.tau_cmd - b.tau_cmd).max() <= 1e-10 * np.abs(b.tau_cmd).max()


def test_input_normalisation_divides_each_input_kind():
    q, qd, q_ref, _, _ = (a[0] for a in _inputs(6))
    ctrl = nnsmc.make_controller("cnnsmc", input_scale=(2.0, 4.0, 0.5))
    np.testing.assert_allclose(ctrl.network_inputs(q, qd, q_ref)[0],
                               np.concatenate((q / 2.0, qd / 4.0, (q_ref - q) / 0.5)))


@pytest.mark.parametrize("acceleration, expected", [("raw", 1.0), ("filtered", None)])
def test_acceleration_estimate_raw_or_filtered(acceleration, expected):
    ts = 0.002
    ctrl = nnsmc.make_controller("dnnsmc", acceleration=acceleration, sample_time_s=ts)
    gain = ctrl.par[k.P_ACCEL_GAIN]
    assert gain == (expected if expected is not None else nnsmc.sampling.lowpass_gain(40.0, ts))
    q = np.zeros(3)
    ctrl.step(q, np.zeros(3), q, q, q)
    ctrl.step(q, np.array([0.01, 0.02, -0.03]), q, q, q)
    np.testing.assert_allclose(ctrl._filter[3:6], gain * np.array([0.01, 0.02, -0.03]) / ts)


@pytest.mark.parametrize("name, options, match", [
    ("cnnsmc", {"learning": False, "eta": 1e-6}, "'eta' has no effect with learning = false"),
    ("cnnsmc", {"learning": False, "learning_order": "learn_first"}, "'learning_order' has no effect"),
    ("dnnsmc", {"acceleration": "raw", "accel_cutoff_hz": 20.0},
     "'accel_cutoff_hz' has no effect with acceleration = 'raw'"),
    ("scnnsmc", {"nominal_pose_rad": (0.1, 0.2, 0.3)}, "'nominal_pose_rad' has no effect with a simplified"),
    ("sdnnsmc", {"nominal_inertia": "configuration"}, "'nominal_inertia' has no effect with a simplified"),
    ("cnnsmc", {"identity_inertia": 0.5}, "'identity_inertia' has no effect with a full controller"),
    ("dnnsmc", {"nominal_inertia": "configuration", "nominal_pose_rad": (0.1, 0.2, 0.3)},
     "'nominal_pose_rad' has no effect with nominal_inertia = 'configuration'"),
    ("cnnsmc", {"nominal_inertia": "exact"}, "nominal_inertia must be one of"),
    ("scnnsmc", {"identity_inertia": 0.0}, "identity_inertia must be > 0"),
    ("cnnsmc", {"learning_order": "later"}, "learning_order must be one of"),
    ("cnnsmc", {"acceleration": "exact"}, "acceleration must be one of"),
    ("cnnsmc", {"output_scale": (1.0, 2.0, 3.0)}, "output_scale must have 2 elements"),
    ("cnnsmc", {"output_scale": 0.0}, "output_scale must be > 0"),
    ("cnnsmc", {"input_scale": (1.0, -1.0, 1.0)}, "input_scale must be > 0"),
])
def test_options_without_effect_or_out_of_range_are_refused(name, options, match):
    with pytest.raises(nnsmc.ConfigError, match=match):
        nnsmc.make_controller(name, **options)


def test_presets_carry_their_reading():
    si = nnsmc.make_controller("cnnsmc", preset="paper-si").options
    assert (si.output_scale, si.input_scale, si.learning_order, si.acceleration, si.accel_cutoff_hz) == \
        ((1.0, 1.0), (1.0, 1.0, 1.0), "control_first", "filtered", 40.0)
    paper = nnsmc.make_controller("cnnsmc", preset="paper").options
    reading = nnsmc.controllers.nnsmc.PAPER_READING
    assert all(getattr(paper, name) == v for name, v in reading.items())
    assert paper.output_scale == nnsmc.controllers.nnsmc.PAPER_OUTPUT_SCALE["cnnsmc"]
    decentralized = nnsmc.make_controller("sdnnsmc", preset="paper").options
    assert decentralized.output_scale == nnsmc.controllers.nnsmc.PAPER_OUTPUT_SCALE["sdnnsmc"]
    assert paper.eta == si.eta == (1e-8,) * 3
    tanh = nnsmc.make_controller("cnnsmc", output_activation="tanh").options
    assert tanh.output_scale == (1000.0, 1000.0)


@pytest.mark.parametrize("name", ["cnnsmc", "dnnsmc"])
def test_a_configuration_inertia_is_the_nominal_m_at_each_measured_q(name):
    """nominal_inertia = "configuration": Mhat is M(q) of the nominal model (its diagonal for the
    decentralized law) at the sample's q, in the compiled kernel and the NumPy reference alike."""
    robot = nnsmc.default_robot()
    compiled = nnsmc.make_controller(name, nominal_inertia="configuration", seed=4)
    reference = nnsmc.make_controller(name, nominal_inertia="configuration", seed=4)
    constant = nnsmc.make_controller(name, seed=4)
    for x in zip(*_inputs(8, n=6)):
        u = compiled.step(*x)
        np.testing.assert_allclose(reference.reference_step(*x), u, rtol=1e-9, atol=1e-9 * np.abs(u).max())
        m = nnsmc.mass_matrix(robot, x[0])
        expected = m if name == "cnnsmc" else np.diag(np.diag(m))
        np.testing.assert_allclose(compiled.m_hat, expected, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(reference.m_hat, expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(compiled.state, reference.state, rtol=1e-9, atol=1e-12)
    assert not np.allclose(constant.m_hat, compiled.m_hat)      # the constant Mhat stays at the nominal pose
    np.testing.assert_array_equal(constant.m_hat, nnsmc.make_controller(name).m_hat)


@pytest.mark.parametrize("name", ["scnnsmc", "sdnnsmc"])
def test_the_identity_inertia_scales_the_simplified_law(name):
    """identity_inertia mu: the input matrix is mu I, so the first torque (before any learning reaches
    the law, control_first) is mu times the SI identity's."""
    unit = nnsmc.make_controller(name, seed=5)
    scaled = nnsmc.make_controller(name, seed=5, identity_inertia=0.3)
    np.testing.assert_array_equal(scaled.m_hat, 0.3 * np.eye(3))
    x = [a[0] for a in _inputs(9)]
    np.testing.assert_allclose(scaled.step(*x), 0.3 * unit.step(*x), rtol=1e-12)


# --- the paper preset's readings, one per controller (issue 25, point 6) -----------------------------

def test_each_controller_of_the_paper_preset_carries_its_own_reading():
    """SCNNSMC's output scale is its own (chosen by stages 2-3 of the reading search run for it,
    docs/RESULTS.md), not CNNSMC's; the rest of the reading is common to the four."""
    module = nnsmc.controllers.nnsmc
    options = {name: nnsmc.make_controller(name, preset="paper").options for name in NN_CONTROLLERS}
    for name, o in options.items():
        assert o.output_scale == module.PAPER_OUTPUT_SCALE[name]
        assert all(getattr(o, field) == value for field, value in module.PAPER_READING.items())
    assert options["scnnsmc"].output_scale != options["cnnsmc"].output_scale
    assert options["scnnsmc"].eta == options["cnnsmc"].eta and options["scnnsmc"].kv == options["cnnsmc"].kv


def _phase_rest_mm(result, ends_s, window_s: float = 0.5) -> list[float]:
    """The mean tip error of the last window_s of each phase ending at ends_s, mm."""
    return [1e3 * float(result.tip_error[(result.t > end - window_s) & (result.t <= end)].mean()) for end in ends_s]


def test_the_paper_preset_scnnsmc_completes_the_paper_scenario_at_rest_where_cnnsmc_scale_does_not():
    """The published gains with SCNNSMC's own scale complete the move and the first payload change,
    rest within the 0.1 mm aim and stay off the torque limits (seed 0); with CNNSMC's scale, what the
    preset gave before, the torque bangs between the limits on every joint most of the run and the
    arm never comes to rest."""
    robot = nnsmc.default_robot()
    scen = nnsmc.scenario("paper", n_changes=1, duration_s=10.0)
    limits = robot.torque_limits_Nm - 1e-9
    own = nnsmc.simulate(robot, nnsmc.make_controller("scnnsmc", preset="paper", seed=0), scen, seed=0)
    assert own.meta["status"] == "completed"
    assert max(_phase_rest_mm(own, (5.0, 10.0))) < 0.1
    assert (np.mean(np.abs(own.tau) >= limits, axis=0) < 0.01).all()
    shared = nnsmc.make_controller("scnnsmc", preset="paper", seed=0,
                                   output_scale=nnsmc.controllers.nnsmc.PAPER_OUTPUT_SCALE["cnnsmc"])
    tied = nnsmc.simulate(robot, shared, scen, seed=0)
    assert tied.meta["status"] != "completed" or min(_phase_rest_mm(tied, (5.0, 10.0))) > 1.0
    assert (np.mean(np.abs(tied.tau) >= limits, axis=0) > 0.5).all()


# --- a computation delay of one sample (compute_delay_samples) ---------------------------------------

@pytest.mark.parametrize("name", NN_CONTROLLERS)
@pytest.mark.parametrize("path", ["compiled", "reference"])
def test_a_one_sample_delay_applies_each_torque_one_sample_later(name, path):
    """compute_delay_samples = 1: the step returns the torque an undelayed twin computed from the
    previous sample (zeros at the first), and learns the same weights from the same samples."""
    now = nnsmc.make_controller(name, preset="paper", seed=5)
    late = nnsmc.make_controller(name, preset="paper", seed=5, compute_delay_samples=1)
    previous = np.zeros(3)
    for x in zip(*_inputs(11, n=6)):
        u_now = (now.step if path == "compiled" else now.reference_step)(*x)
        u_late = (late.step if path == "compiled" else late.reference_step)(*x)
        np.testing.assert_array_equal(u_late, previous)
        previous = u_now
    np.testing.assert_array_equal(late.w_out, now.w_out)
    np.testing.assert_array_equal(late.w_hidden, now.w_hidden)
    late.reset()
    assert not late._delayed.any()


def test_a_delayed_controller_holds_the_applied_torque_on_a_rejected_sample_and_saves_the_pending_one(tmp_path):
    late = nnsmc.make_controller("cnnsmc", preset="paper", seed=5, compute_delay_samples=1)
    x = [a[0] for a in _inputs(3)]
    late.step(*x)
    applied = late.step(*x)
    pending = late._delayed.copy()
    bad = [np.full(3, np.nan), *x[1:]]
    np.testing.assert_array_equal(late.step(*bad), applied)
    np.testing.assert_array_equal(late._delayed, pending)
    path = late.save_state(tmp_path / "late.npz")
    other = nnsmc.make_controller("cnnsmc", preset="paper", seed=9, compute_delay_samples=1)
    other.load_state(path)
    np.testing.assert_array_equal(other.step(*x), late.step(*x))
    with pytest.raises(nnsmc.ConfigError, match="holds the arrays"):
        nnsmc.make_controller("cnnsmc", preset="paper", seed=9).load_state(path)


@pytest.mark.parametrize("value", [2, -1, 0.5, True, "one"])
def test_a_delay_other_than_zero_or_one_sample_is_refused(value):
    with pytest.raises(nnsmc.ConfigError, match="compute_delay_samples must be one of"):
        nnsmc.make_controller("cnnsmc", compute_delay_samples=value)


@pytest.mark.parametrize("name", NN_CONTROLLERS)
def test_the_delay_in_the_closed_loop_python_and_compiled_alike(name):
    """Both engines give the same record bit for bit with the delay, each record's command is the
    undelayed law's of the previous sample's measurement (replayed), and delay 0 is the record of the
    option left out."""
    robot = nnsmc.default_robot()
    scen = nnsmc.scenario("paper", n_changes=1, duration_s=6.0)
    sensor = nnsmc.SensorConfig(noise_counts=1.5)

    def run(engine, **options):
        return nnsmc.simulate(robot, nnsmc.make_controller(name, preset="paper", seed=2, **options), scen,
                              sensor=sensor, seed=3, engine=engine)

    late = {engine: run(engine, compute_delay_samples=1) for engine in ("compiled", "python")}
    for field in ("q", "qd", "q_meas", "qd_meas", "tau_cmd", "tau", "tip_error"):
        np.testing.assert_array_equal(getattr(late["compiled"], field), getattr(late["python"], field))
    r = late["compiled"]
    twin = nnsmc.make_controller(name, preset="paper", seed=2)
    computed = np.array([twin.step(r.q_meas[k], r.qd_meas[k], r.q_ref[k], r.qd_ref[k], r.qdd_ref[k])
                         for k in range(len(r.t))])
    m = int(np.isfinite(r.tau_cmd).all(axis=1).sum())   # a run that stops has no command at its last sample
    assert np.isfinite(r.tau_cmd[:m]).all() and m >= len(r.t) - 1
    np.testing.assert_array_equal(r.tau_cmd[0], np.zeros(3))
    np.testing.assert_array_equal(r.tau_cmd[1:m], computed[:m - 1])
    default = run("compiled")
    for field in ("q", "tau_cmd", "tau"):
        np.testing.assert_array_equal(getattr(run("compiled", compute_delay_samples=0), field),
                                      getattr(default, field))
    assert not np.array_equal(r.tau_cmd, default.tau_cmd)
