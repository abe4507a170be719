"""Forward kinematics, the tip Jacobian and the closed-form inverse kinematics."""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import ROBOT, joint_angles
from hypothesis import assume, given
from hypothesis import strategies as st

import nnsmc
from nnsmc.model.kinematics import tip_positions

G = ROBOT.geometry
A2, D3, D4, A3, H = G.upper_arm_m, G.shoulder_offset_m, G.forearm_m, G.forearm_offset_m, G.shoulder_height_m
PHI = np.arctan2(A3, D4)          # the elbow-up branch is q3 >= PHI
R_FOREARM = np.hypot(D4, A3)
LIMITS = ROBOT.position_limits_rad


def _reach_in_arm_plane(q):
    """Tip coordinate along the arm's forward direction in the waist frame (> 0: forward branch)."""
    return A2 * np.cos(q[1]) + R_FOREARM * np.cos(q[1] - q[2] + PHI)


def test_zero_pose_is_stretched_along_x():
    np.testing.assert_allclose(nnsmc.tip_position(ROBOT, np.zeros(3)), [A2 + D4, D3, H + A3],
                               rtol=0, atol=1e-15)


def test_joint_directions_match_the_conventions():
    """Joint 1 turns about +z, a positive joint 2 lifts the arm, a positive joint 3 lowers the forearm."""
    p0 = nnsmc.tip_position(ROBOT, np.zeros(3))
    p1 = nnsmc.tip_position(ROBOT, [np.pi / 2, 0.0, 0.0])
    np.testing.assert_allclose(p1, [-D3, A2 + D4, H + A3], atol=1e-15)
    assert nnsmc.tip_position(ROBOT, [0.0, 0.1, 0.0])[2] > p0[2]
    assert nnsmc.tip_position(ROBOT, [0.0, 0.0, 0.1])[2] < p0[2]
    # straight up: the tip is above the shoulder by a2 + d4 (the a3 offset now points along -x)
    np.testing.assert_allclose(nnsmc.tip_position(ROBOT, [0.0, np.pi / 2, 0.0]), [-A3, D3, H + A2 + D4],
                               atol=1e-15)


@given(q=joint_angles())
def test_distance_from_shoulder_depends_on_the_elbow_only(q):
    p = nnsmc.tip_position(ROBOT, q)
    d = np.linalg.norm(p - np.array([0.0, 0.0, H]))
    # lateral offset d3, in-plane distance from the law of cosines with the angle between the links
    in_plane = A2 ** 2 + R_FOREARM ** 2 + 2 * A2 * R_FOREARM * np.cos(PHI - q[2])
    assert d ** 2 == pytest.approx(D3 ** 2 + in_plane, rel=1e-12)


@given(q=joint_angles())
def test_jacobian_matches_central_differences(q):
    h = 1e-6
    fd = np.column_stack([(nnsmc.tip_position(ROBOT, q + h * e) - nnsmc.tip_position(ROBOT, q - h * e)) / (2 * h)
                          for e in np.eye(3)])
    np.testing.assert_allclose(nnsmc.tip_jacobian(ROBOT, q), fd, rtol=0, atol=1e-8)


@st.composite
def branch_angles(draw, margin: float = 0.05):
    """q on the documented IK branch, away from its singularities: q3 - atan2(a3, d4) in
    [margin, pi - margin] (elbow up, not stretched or folded), forward reach >= 5 cm."""
    q1 = draw(st.floats(LIMITS[0, 0], LIMITS[0, 1]))
    q2 = draw(st.floats(LIMITS[1, 0], LIMITS[1, 1]))
    q3 = draw(st.floats(PHI + margin, min(LIMITS[2, 1], PHI + np.pi - margin)))
    q = np.array([q1, q2, q3])
    assume(_reach_in_arm_plane(q) > 0.05)
    return q


@given(q=branch_angles())
def test_inverse_kinematics_recovers_q_on_its_branch(q):
    p = nnsmc.tip_position(ROBOT, q)
    q_ik = nnsmc.inverse_kinematics(ROBOT, p)
    np.testing.assert_allclose(q_ik, q, rtol=0, atol=1e-8)
    np.testing.assert_allclose(nnsmc.tip_position(ROBOT, q_ik), p, rtol=0, atol=1e-12)


@given(q=joint_angles())
def test_inverse_kinematics_reaches_any_reachable_pose(q):
    """Whatever branch q was on, the IK answer puts the tip at the same point, on the documented branch."""
    p = nnsmc.tip_position(ROBOT, q)
    assume(np.hypot(p[0], p[1]) > D3 + 1e-3)
    assume(abs(np.sin(PHI - q[2])) > 1e-3)  # away from stretched/folded where acos is ill-conditioned
    q_ik = nnsmc.inverse_kinematics(ROBOT, p)
    np.testing.assert_allclose(nnsmc.tip_position(ROBOT, q_ik), p, rtol=0, atol=1e-9)
    assert q_ik[2] >= PHI - 1e-9
    assert _reach_in_arm_plane(q_ik) >= -1e-9


@pytest.mark.parametrize("target, why", [
    ((2.0, 0.0, H), "distance"),                    # beyond a2 + forearm
    ((0.0, 0.0, H + 0.5), "shoulder offset"),       # on the waist axis: closer than d3
    ((0.05, 0.05, 0.2), "shoulder offset"),
    ((0.0, D3, H), "distance"),                     # at the shoulder itself: closer than |a2 - r|
    ((0.3, 0.3, H + 0.9), "distance"),
])
def test_unreachable_targets_raise(target, why):
    with pytest.raises(nnsmc.ConfigError, match=why):
        nnsmc.inverse_kinematics(ROBOT, target)


def test_inverse_kinematics_validates_input():
    with pytest.raises(nnsmc.ConfigError, match="p"):
        nnsmc.inverse_kinematics(ROBOT, (0.5, 0.1))
    with pytest.raises(nnsmc.ConfigError, match="finite"):
        nnsmc.inverse_kinematics(ROBOT, (0.5, np.nan, 0.6))


def test_batch_tip_positions_match_single():
    q = np.array([[0.0, 0.0, 0.0], [0.3, -0.2, 1.0], [-1.0, 1.5, -2.0]])
    np.testing.assert_array_equal(tip_positions(ROBOT, q), np.array([nnsmc.tip_position(ROBOT, qi) for qi in q]))
