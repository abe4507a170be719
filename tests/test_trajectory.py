"""The quintic point-to-point reference and holds."""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import ROBOT, joint_angles
from hypothesis import given
from hypothesis import strategies as st

import nnsmc
from nnsmc.sim.trajectory import QUINTIC_PEAK_SPEED, ptp_duration

Q0 = (0.1, -0.2, 0.3)
GOAL = (1.1, 0.8, -0.9)
START, T = 0.5, 1.2


def _traj():
    return nnsmc.Trajectory(Q0, (nnsmc.PTPMove(START, T, GOAL),))


def _at(traj, t):
    q, qd, qdd = traj.sample(np.atleast_1d(np.asarray(t, dtype=float)))
    return q, qd, qdd


def test_starts_and_ends_at_rest_at_the_right_positions():
    q, qd, qdd = _at(_traj(), [0.0, 0.2, START, START + T, START + T + 0.7])
    np.testing.assert_array_equal(q[:3], np.tile(Q0, (3, 1)))
    np.testing.assert_allclose(q[3:], np.tile(GOAL, (2, 1)), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(qd, np.zeros((5, 3)))
    np.testing.assert_array_equal(qdd, np.zeros((5, 3)))


def test_shapes():
    q, qd, qdd = _at(_traj(), np.linspace(0, 3, 17))
    assert q.shape == qd.shape == qdd.shape == (17, 3)


def test_derivatives_match_finite_differences():
    traj = _traj()
    h = 1e-6
    t = np.linspace(START - 0.1, START + T + 0.1, 101)
    q, qd, qdd = _at(traj, t)
    qp, qdp, _ = _at(traj, t + h)
    qm, qdm, _ = _at(traj, t - h)
    np.testing.assert_allclose((qp - qm) / (2 * h), qd, rtol=0, atol=1e-7)
    np.testing.assert_allclose((qdp - qdm) / (2 * h), qdd, rtol=0, atol=1e-6)
    # the acceleration is continuous at both ends (minimum jerk): nearly zero just inside the move
    _, _, qdd_in = _at(traj, [START + 1e-4, START + T - 1e-4])
    assert np.max(np.abs(qdd_in)) < 1e-2


def test_peak_speed_is_15_over_8_delta_over_T():
    traj = _traj()
    delta = np.array(GOAL) - np.array(Q0)
    _, qd_mid, _ = _at(traj, START + T / 2)
    np.testing.assert_allclose(qd_mid[0], QUINTIC_PEAK_SPEED * delta / T, rtol=1e-14)
    assert QUINTIC_PEAK_SPEED == 15.0 / 8.0
    _, qd, _ = _at(traj, np.linspace(0, 3, 3001))
    np.testing.assert_allclose(np.max(np.abs(qd), axis=0), 15.0 / 8.0 * np.abs(delta) / T, rtol=1e-6)
    # the speed never changes sign during the move (monotone position)
    assert np.all(qd * np.sign(delta) >= 0.0)


@given(start=joint_angles(), goal=joint_angles(), fraction=st.floats(0.05, 1.0))
def test_ptp_duration_respects_speed_limits(start, goal, fraction):
    limits = fraction * ROBOT.speed_limits_rad_s
    duration = ptp_duration(start, goal, limits)
    if np.max(np.abs(goal - start)) < 1e-9:
        return
    traj = nnsmc.Trajectory(tuple(start), (nnsmc.PTPMove(0.0, duration, tuple(goal)),))
    _, qd, _ = _at(traj, np.array([duration / 2]))
    peak = np.abs(qd[0])
    assert np.all(peak <= limits * (1 + 1e-12))
    assert np.max(peak / limits) == pytest.approx(1.0, rel=1e-12)  # and it is the shortest such duration


def test_moves_chain_and_hold_in_between():
    mid = (0.5, 0.5, 0.5)
    traj = nnsmc.Trajectory(Q0, (nnsmc.PTPMove(0.0, 1.0, mid), nnsmc.PTPMove(2.0, 0.5, GOAL)))
    assert traj.end_s == 2.5
    q, qd, _ = _at(traj, [1.0, 1.5, 2.0, 2.25, 3.0])
    np.testing.assert_allclose(q[:3], np.tile(mid, (3, 1)), atol=1e-15)
    np.testing.assert_array_equal(qd[:3], np.zeros((3, 3)))
    np.testing.assert_allclose(q[3], (np.array(mid) + np.array(GOAL)) / 2, atol=1e-15)  # s(1/2) = 1/2
    np.testing.assert_allclose(q[4], GOAL, atol=1e-15)


def test_hold_is_constant():
    traj = nnsmc.Trajectory(Q0)
    assert traj.end_s == 0.0
    q, qd, qdd = _at(traj, np.linspace(0, 5, 11))
    np.testing.assert_array_equal(q, np.tile(Q0, (11, 1)))
    assert not qd.any() and not qdd.any()


def test_invalid_moves_raise():
    with pytest.raises(nnsmc.ConfigError, match="overlap"):
        nnsmc.Trajectory(Q0, (nnsmc.PTPMove(0.0, 1.0, GOAL), nnsmc.PTPMove(0.5, 1.0, Q0)))
    with pytest.raises(nnsmc.ConfigError, match="duration_s"):
        nnsmc.PTPMove(0.0, 0.0, GOAL)
    with pytest.raises(nnsmc.ConfigError, match="start_s"):
        nnsmc.PTPMove(-1.0, 1.0, GOAL)
    with pytest.raises(nnsmc.ConfigError, match="goal_rad"):
        nnsmc.PTPMove(0.0, 1.0, (1.0, float("inf")))
    with pytest.raises(nnsmc.ConfigError, match="goal_rad has 2 values but q0_rad has 3"):
        nnsmc.Trajectory(Q0, (nnsmc.PTPMove(0.0, 1.0, (1.0, 2.0)),))
    with pytest.raises(nnsmc.ConfigError, match="q0_rad"):
        nnsmc.Trajectory((0.0, float("nan"), 0.0))


def test_scenario_move_duration_from_the_speed_limits():
    robot = nnsmc.default_robot()
    scen = nnsmc.scenario("ptp", move_duration_s=None, speed_fraction=0.5)
    q_ref, qd_ref, _ = scen.trajectory.sample(np.arange(scen.n_samples) * scen.sample_time_s)
    peak = np.abs(qd_ref).max(axis=0)
    assert np.all(peak <= 0.5 * robot.speed_limits_rad_s + 1e-9)
    assert np.isclose(np.max(peak / (0.5 * robot.speed_limits_rad_s)), 1.0, atol=1e-3)  # the binding joint
    with pytest.raises(nnsmc.ConfigError, match="speed_fraction"):
        nnsmc.scenario("ptp", move_duration_s=None, speed_fraction=1.5)


WAYPOINT_TIMES = [0.0, 1.0, 2.5, 3.0]
JOINT_WAYPOINTS = [[0.0, 0.0, 0.0], [0.5, 0.2, -0.3], [1.0, 1.0, 1.0], [1.2, 0.8, 1.0]]


def test_joint_spline_is_the_clamped_cubic_spline_with_its_exact_derivatives():
    from scipy.interpolate import CubicSpline

    from nnsmc.sim.trajectory import JointSpline

    spline = JointSpline(WAYPOINT_TIMES, JOINT_WAYPOINTS)
    reference = CubicSpline(WAYPOINT_TIMES, np.array(JOINT_WAYPOINTS), bc_type="clamped")
    t = np.linspace(0.0, 3.0, 601)
    q, qd, qdd = spline.sample(t)
    for order, ours in enumerate((q, qd, qdd)):
        np.testing.assert_allclose(ours, reference(t, order), atol=1e-12)
    np.testing.assert_allclose(q[[0, 200, 500, 600]], np.array(JOINT_WAYPOINTS), atol=1e-12)
    before, _, _ = spline.sample(np.array([-1.0]))
    after, qd_after, qdd_after = spline.sample(np.array([5.0]))
    np.testing.assert_array_equal(before[0], JOINT_WAYPOINTS[0])
    np.testing.assert_array_equal(after[0], JOINT_WAYPOINTS[-1])
    assert not qd_after.any() and not qdd_after.any()


def test_tip_path_follows_its_waypoints_through_inverse_kinematics():
    from nnsmc.sim.trajectory import TipPath

    robot = nnsmc.default_robot()
    start = nnsmc.tip_position(robot, [1.0, 1.0, 1.5])
    points = [start, start + [0.0, 0.0, 0.1], start + [0.05, 0.05, 0.1], start + [0.05, 0.05, 0.0]]
    path = TipPath(robot, [0.0, 1.0, 2.0, 3.0], [list(p) for p in points])
    t = np.linspace(0.0, 3.0, 301)
    q, qd, qdd = path.sample(t)
    tips = np.array([nnsmc.tip_position(robot, qk) for qk in q])
    np.testing.assert_allclose(tips[[0, 100, 200, 300]], np.array(points), atol=1e-12)
    p, p_dot = path._point(t)
    np.testing.assert_allclose(tips, p, atol=1e-12)
    np.testing.assert_allclose([nnsmc.tip_jacobian(robot, qk) @ vk for qk, vk in zip(q, qd)], p_dot, atol=1e-9)
    np.testing.assert_allclose(np.gradient(qd, t, axis=0)[5:-5], qdd[5:-5], atol=2e-2)   # consistent derivatives
    with pytest.raises(nnsmc.ConfigError, match="unreachable"):
        TipPath(robot, [0.0, 1.0], [list(start), [3.0, 0.0, 0.5]])


def test_a_waypoint_scenario_from_an_experiment_file(tmp_path):
    from nnsmc.studies.configuration import ExperimentConfig, Prepared

    path = tmp_path / "waypoints.toml"
    path.write_text('controller = "pd"\n[scenario]\nname = "waypoints"\ntimes_s = [0.0, 1.0, 2.5, 3.0]\n'
                    'q_rad = [[0, 0, 0], [0.5, 0.2, -0.3], [1, 1, 1], [1.2, 0.8, 1.0]]\npayload_kg = 2.0\n'
                    'payload_time_s = 3.5\nduration_s = 5.0\n')
    prepared = Prepared(ExperimentConfig.from_toml(path))
    result = prepared.run()
    assert result.completed and result.meta["scenario"]["name"] == "waypoints"
    np.testing.assert_allclose(result.q_ref[1250], JOINT_WAYPOINTS[2], atol=1e-12)    # t = 2.5 s
    assert result.payload_kg[-1] == 2.0 and [p["label"] for p in result.meta["scenario"]["phases"]] == ["ptp", "load1"]


@pytest.mark.parametrize("options, match", [
    ({"q_rad": JOINT_WAYPOINTS}, "needs times_s and exactly one"),
    ({"times_s": WAYPOINT_TIMES, "q_rad": JOINT_WAYPOINTS, "tip_m": JOINT_WAYPOINTS}, "exactly one"),
    ({"times_s": [0.0, 1.0, 1.0, 2.0], "q_rad": JOINT_WAYPOINTS}, "increase strictly"),
    ({"times_s": WAYPOINT_TIMES, "q_rad": JOINT_WAYPOINTS[:3]}, "expected 4 points of 3 values"),
])
def test_bad_waypoints_are_refused(options, match):
    with pytest.raises(nnsmc.ConfigError, match=match):
        nnsmc.scenario("waypoints", **options)
