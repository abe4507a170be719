"""The plant's fixed-step RK4 against SciPy's DOP853 at tight tolerances, on a recorded torque sequence."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import nnsmc
from nnsmc.sim.integrators import _integrate_held, state_derivative

TS = 0.002
STATE_TOL_RAD = 1e-7


@pytest.fixture(scope="module")
def recorded(robot):
    """A 2 s PD run through a PTP move (no payload change), and its applied torques."""
    scen = nnsmc.Scenario(name="record", duration_s=2.0,
                          trajectory=nnsmc.Trajectory((0.0, 0.0, 0.0), (nnsmc.PTPMove(0.0, 1.0, (1.0, 1.0, 1.0)),)))
    result = nnsmc.simulate(robot, nnsmc.make_controller("pd", robot), scen)
    assert result.completed
    assert np.max(np.abs(result.qd)) > 1.0  # a real motion, not a hold
    return result


@pytest.fixture(scope="module")
def reference(robot, recorded):
    """DOP853 (rtol = atol = 1e-12), each 2 ms interval separately with that sample's constant torque."""
    a = robot.arrays
    x = np.concatenate((recorded.q[0], recorded.qd[0]))
    for k in range(len(recorded.t) - 1):
        sol = solve_ivp(state_derivative(a, recorded.tau[k]), (0.0, TS), x, method="DOP853",
                        rtol=1e-12, atol=1e-12)
        assert sol.success
        x = sol.y[:, -1]
    return x


def _replay(robot, recorded, substeps=None):
    plant = nnsmc.AnalyticPlant(robot) if substeps is None else nnsmc.AnalyticPlant(robot, substeps=substeps)
    plant.reset(recorded.q[0], recorded.qd[0])
    for k in range(len(recorded.t) - 1):
        plant.advance(recorded.tau[k], TS)
    return plant.state


def test_replay_reproduces_the_run_exactly(robot, recorded):
    """The loop applies exactly result.tau (no disturbance here) with the plant's default substeps."""
    q, qd = _replay(robot, recorded)
    np.testing.assert_array_equal(q, recorded.q[-1])
    np.testing.assert_array_equal(qd, recorded.qd[-1])


def test_default_substeps_match_scipy_dop853(robot, recorded, reference):
    """The default (2 RK4 steps per 2 ms sample) stays far below one encoder count (9.6e-6 rad)."""
    q, qd = _replay(robot, recorded)
    err_q = np.max(np.abs(q - reference[:3]))
    err_qd = np.max(np.abs(qd - reference[3:]))
    print(f"RK4 x{nnsmc.AnalyticPlant(robot).substeps} vs DOP853 after 2 s: |q err| = {err_q:.3g} rad, "
          f"|qd err| = {err_qd:.3g} rad/s")
    assert err_q < STATE_TOL_RAD
    assert err_qd < 100 * STATE_TOL_RAD


def test_rk4_converges_at_fourth_order(robot, recorded, reference):
    """Halving the step cuts the global error by about 2^4 (a wrong RK4 coefficient drops the order)."""
    err = {}
    for substeps in (1, 2, 4):
        q, _ = _replay(robot, recorded, substeps=substeps)
        err[substeps] = np.max(np.abs(q - reference[:3]))
    assert 8.0 < err[1] / err[2] < 40.0, err
    assert 8.0 < err[2] / err[4] < 40.0, err


def test_arm_held_by_its_gravity_torque_stays_put():
    robot = nnsmc.default_robot().without_friction()
    q0 = np.array([0.2, 0.7, 1.1])
    q, qd = _integrate_held(robot.arrays, q0, np.zeros(3), nnsmc.gravity_torque(robot, q0), 0.5, 250)
    np.testing.assert_allclose(q, q0, rtol=0, atol=1e-13)
    np.testing.assert_allclose(qd, 0.0, rtol=0, atol=1e-12)


def test_single_rk4_step_against_taylor_expansion():
    """One step of size h from rest: q(h) = q0 + 1/2 qdd0 h^2 + O(h^3), qd(h) = qdd0 h + O(h^2)
    (frictionless: the stiff tanh Coulomb term would make the O(h^3) term large)."""
    robot = nnsmc.default_robot().without_friction()
    q0 = np.array([0.2, 0.7, 1.1])
    tau = np.array([20.0, 10.0, 5.0])
    qdd0 = nnsmc.forward_dynamics(robot, q0, np.zeros(3), tau)
    h = 1e-4
    q1, qd1 = _integrate_held(robot.arrays, q0, np.zeros(3), tau, h, 1)   # one RK4 step of size h
    np.testing.assert_allclose(q1 - q0, 0.5 * qdd0 * h ** 2, rtol=1e-3)
    np.testing.assert_allclose(qd1, qdd0 * h, rtol=1e-3)


def test_plant_validates_substeps(robot):
    for bad in (0, -1, 2.5, "4"):
        with pytest.raises(nnsmc.ConfigError, match="substeps"):
            nnsmc.AnalyticPlant(robot, substeps=bad)


def test_plant_state_is_a_copy_and_payload_changes_dynamics(robot):
    plant = nnsmc.AnalyticPlant(robot)
    q0 = np.array([0.0, 0.5, 0.5])
    plant.reset(q0, np.zeros(3))
    q, _ = plant.state
    q[0] = 99.0
    np.testing.assert_array_equal(plant.state[0], q0)
    hold = nnsmc.gravity_torque(robot, q0)
    plant.advance(hold, 0.1)
    np.testing.assert_allclose(plant.state[0], q0, atol=1e-12)
    plant.set_payload(nnsmc.Payload(5.0))
    assert plant.robot.payload.mass_kg == 5.0
    plant.advance(hold, 0.1)
    assert plant.state[0][1] < q0[1] - 1e-3   # the unheld payload pulls the shoulder down
