"""Rigid-body dynamics: properties of M, h, G, F, and agreement with MuJoCo as an independent engine."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest
from _helpers import (
    ROBOT,
    box_inertias,
    close_rel,
    joint_accelerations,
    joint_angles,
    joint_speeds,
    mujoco_forward,
    mujoco_model,
    payloads,
)
from hypothesis import given, settings
from hypothesis import strategies as st

import nnsmc
from nnsmc.model.dynamics import kinetic_energy, potential_energy

RTOL = 1e-9
G_VEC = np.array([0.0, 0.0, -9.81])


def _robot(payload: nnsmc.Payload) -> nnsmc.Robot:
    return ROBOT.with_payload(payload)


def _without_coulomb(robot: nnsmc.Robot) -> nnsmc.Robot:
    return replace(robot, joints=tuple(replace(j, coulomb_Nm=0.0) for j in robot.joints))


# --- M(q) ---------------------------------------------------------------------------------------

@given(q=joint_angles(), payload=payloads())
def test_mass_matrix_symmetric_positive_definite(q, payload):
    m = nnsmc.mass_matrix(_robot(payload), q)
    assert m.shape == (3, 3) and m.dtype == np.float64
    np.testing.assert_array_equal(m, m.T)
    eig = np.linalg.eigvalsh(m)
    # the smallest eigenvalue is at least the smallest rotor inertia (armature adds J_rotor on the diagonal)
    assert eig.min() >= 0.02 * (1.0 - 1e-9)


@given(q=joint_angles(), qd=joint_speeds(), payload=payloads())
@settings(max_examples=100)
def test_mass_matrix_and_bias_match_mujoco(q, qd, payload):
    robot = _robot(payload)
    model, data = mujoco_model(robot)
    mujoco_forward(model, data, q, qd)
    m_ref = np.zeros((3, 3))
    mujoco.mj_fullM(model, data, m_ref)
    bias_ref = np.zeros(3)
    mujoco.mj_rne(model, data, 0, bias_ref)
    m = nnsmc.mass_matrix(robot, q)
    bias = nnsmc.bias_torque(robot, q, qd)
    assert close_rel(m, m_ref, RTOL), (m, m_ref)
    assert close_rel(bias, bias_ref, RTOL), (bias, bias_ref)
    # and the velocity-dependent part alone (gravity removed), so Coriolis errors are not hidden by G
    mujoco_forward(model, data, q, np.zeros(3))
    grav_ref = np.zeros(3)
    mujoco.mj_rne(model, data, 0, grav_ref)
    assert close_rel(bias - nnsmc.gravity_torque(robot, q), bias_ref - grav_ref, RTOL, 1e-10)


def test_a_tiny_product_of_inertia_gives_its_gyroscopic_torque():
    """A payload at rest at q = 0 turning about the elbow's y axis at 1 rad/s: dL/dt = w x (I w) has
    z component -Ixy, the waist torque it takes, however small Ixy is. MuJoCo (compiled from the same
    MJCF) misses a product of 5e-10 kg m^2 when two principal moments are equal, so the random payloads
    of the MuJoCo comparisons carry no products below 1e-6 of their trace (_helpers.box_inertias)."""
    ixy = -5.209941327819352e-10
    payload = nnsmc.Payload(1.0, (0.010416666666666598, 0.0065104166666667355, 0.006510416666666666, ixy, 0.0, 0.0))
    q, qd = np.zeros(3), np.array([0.0, 0.0, 1.0])
    loaded = nnsmc.bias_torque(ROBOT.with_payload(payload), q, qd)
    diagonal = nnsmc.bias_torque(ROBOT.with_payload(nnsmc.Payload(1.0, (*payload.inertia_kgm2[:3], 0, 0, 0))), q, qd)
    assert loaded[0] - diagonal[0] == pytest.approx(-ixy, rel=1e-6)


def test_mujoco_rne_excludes_joint_damping():
    """mj_rne returns bias forces only: the damping written by to_mjcf shows up in qfrc_passive."""
    q = np.array([0.3, -0.5, 1.1])
    qd = np.array([1.0, -2.0, 3.0])
    out = {}
    for damping in (True, False):
        model, data = mujoco_model(ROBOT, include_damping=damping)
        mujoco_forward(model, data, q, qd)
        rne = np.zeros(3)
        mujoco.mj_rne(model, data, 0, rne)
        out[damping] = (rne, data.qfrc_passive.copy(), data.qfrc_bias.copy())
    np.testing.assert_allclose(out[True][0], out[False][0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(out[True][0], out[True][2], rtol=0, atol=1e-12)
    viscous = np.array([j.viscous_Nms for j in ROBOT.joints])
    np.testing.assert_allclose(out[True][1], -viscous * qd, rtol=1e-12)
    np.testing.assert_array_equal(out[False][1], np.zeros(3))


@given(q=joint_angles(), qd=joint_speeds(), payload=payloads(),
       frac=st.tuples(*(st.floats(-0.95, 0.95) for _ in range(3))).map(np.array))
def test_forward_dynamics_matches_mujoco_with_viscous_damping(q, qd, payload, frac):
    """MuJoCo's qacc under motor torque, with the viscous friction as damping (it has no tanh Coulomb)."""
    robot = _without_coulomb(_robot(payload))
    tau = frac * robot.torque_limits_Nm
    model, data = mujoco_model(robot, include_damping=True)
    mujoco_forward(model, data, q, qd, ctrl=tau)
    qdd = nnsmc.forward_dynamics(robot, q, qd, tau)
    assert close_rel(qdd, data.qacc, 1e-8, 1e-9), (qdd, data.qacc)


@given(q=joint_angles(), payload=payloads())
def test_tip_site_matches_mujoco(q, payload):
    robot = _robot(payload)
    model, data = mujoco_model(robot)
    mujoco_forward(model, data, q, np.zeros(3))
    site = model.site("tip").id
    np.testing.assert_allclose(nnsmc.tip_position(robot, q), data.site_xpos[site], rtol=0, atol=1e-12)
    jacp = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jacp, None, site)
    np.testing.assert_allclose(nnsmc.tip_jacobian(robot, q), jacp, rtol=0, atol=1e-12)


# --- inverse / forward dynamics -----------------------------------------------------------------

@given(q=joint_angles(), qd=joint_speeds(), qdd=joint_accelerations(), payload=payloads())
def test_forward_dynamics_inverts_inverse_dynamics(q, qd, qdd, payload):
    robot = _robot(payload)
    tau = nnsmc.inverse_dynamics(robot, q, qd, qdd)
    assert close_rel(nnsmc.forward_dynamics(robot, q, qd, tau), qdd, RTOL, 1e-9)


@given(q=joint_angles(), qd=joint_speeds(), payload=payloads(),
       frac=st.tuples(*(st.floats(-1.0, 1.0) for _ in range(3))).map(np.array))
def test_inverse_dynamics_inverts_forward_dynamics(q, qd, payload, frac):
    robot = _robot(payload)
    tau = frac * robot.torque_limits_Nm
    qdd = nnsmc.forward_dynamics(robot, q, qd, tau)
    assert close_rel(nnsmc.inverse_dynamics(robot, q, qd, qdd), tau, RTOL, 1e-9)


@given(q=joint_angles(), qd=joint_speeds(), qdd=joint_accelerations(), payload=payloads())
def test_inverse_dynamics_is_eq1(q, qd, qdd, payload):
    """T = M qdd + (h + G) + F term by term."""
    robot = _robot(payload)
    expected = (nnsmc.mass_matrix(robot, q) @ qdd + nnsmc.bias_torque(robot, q, qd)
                + nnsmc.friction_torque(robot, qd))
    assert close_rel(nnsmc.inverse_dynamics(robot, q, qd, qdd), expected, 1e-12, 1e-10)


# --- gravity --------------------------------------------------------------------------------------

@given(q=joint_angles(), payload=payloads())
def test_gravity_torque_is_bias_at_rest(q, payload):
    robot = _robot(payload)
    np.testing.assert_array_equal(nnsmc.gravity_torque(robot, q), nnsmc.bias_torque(robot, q, np.zeros(3)))


@given(q=joint_angles(), payload=payloads())
def test_gravity_torque_is_gradient_of_potential_energy(q, payload):
    """G(q) = dV/dq (the torque that holds the arm still), by central differences."""
    robot = _robot(payload)
    h = 1e-6
    grad = np.array([(potential_energy(robot, q + h * e) - potential_energy(robot, q - h * e)) / (2 * h)
                     for e in np.eye(3)])
    np.testing.assert_allclose(nnsmc.gravity_torque(robot, q), grad, rtol=0, atol=1e-6)


def test_gravity_torque_known_poses():
    """Hand computations on the Puma560-derived arm (diagonal link inertias). Stretched horizontally
    (q = 0) the shoulder must push up (G2 > 0, joint 2 about -y) and the elbow must hold the forearm up (G3 < 0, joint
    3 about +y). Pointing straight up (q2 = pi/2, q3 = 0) only the upper arm's small COM offset z = 0.006 m is off the
    vertical."""
    puma = nnsmc.builtin_robot("puma560")
    g = nnsmc.gravity_torque(puma, np.zeros(3))
    assert g[0] == pytest.approx(0.0, abs=1e-12)
    # upper arm 17.4 kg at com x = 0.068; forearm 4.8 kg at com x = a2 + 0.070
    assert g[1] == pytest.approx(9.81 * (17.4 * 0.068 + 4.8 * (0.4318 + 0.070)), rel=1e-12)
    assert g[2] == pytest.approx(-9.81 * 4.8 * 0.070, rel=1e-12)
    g_up = nnsmc.gravity_torque(puma, np.array([0.0, np.pi / 2, 0.0]))
    np.testing.assert_allclose(g_up, [0.0, -9.81 * 17.4 * 0.006, 0.0], rtol=1e-12, atol=1e-12)


@given(q=joint_angles(), mass=st.floats(0.1, 15.0), data=st.data())
def test_payload_changes_gravity_by_point_mass_amount(q, mass, data):
    """G_with - G_without = dV_payload/dq = -J(q)^T (m g), g = (0, 0, -9.81): independent of its inertia."""
    payload = nnsmc.Payload(mass, data.draw(box_inertias(mass))) if data.draw(st.booleans()) \
        else nnsmc.Payload(mass)
    diff = nnsmc.gravity_torque(ROBOT.with_payload(payload), q) - nnsmc.gravity_torque(ROBOT, q)
    expected = -nnsmc.tip_jacobian(ROBOT, q).T @ (mass * G_VEC)
    np.testing.assert_allclose(diff, expected, rtol=1e-10, atol=1e-10)


@given(q=joint_angles(), mass=st.floats(0.1, 15.0))
def test_point_payload_changes_mass_matrix_by_m_JtJ(q, mass):
    diff = nnsmc.mass_matrix(ROBOT.with_payload(mass), q) - nnsmc.mass_matrix(ROBOT, q)
    jac = nnsmc.tip_jacobian(ROBOT, q)
    np.testing.assert_allclose(diff, mass * jac.T @ jac, rtol=1e-10, atol=1e-10)


# --- Coriolis / centrifugal -----------------------------------------------------------------------

FD_STEP = 1e-6


def _dm_dq(robot, q, h=FD_STEP):
    return np.array([(nnsmc.mass_matrix(robot, q + h * e) - nnsmc.mass_matrix(robot, q - h * e)) / (2 * h)
                     for e in np.eye(3)])  # [k, i, j] = dM_ij / dq_k


def _fd_roundoff(robot, q, qd, h=FD_STEP) -> float:
    """A bound on the rounding error of a sum of dM/dq qd qd terms from _dm_dq: each difference quotient
    carries about eps |M_ij| / h, which the velocities multiply (|qd|_1 |qd|^T |M| |qd|, a few eps)."""
    m = np.abs(nnsmc.mass_matrix(robot, q))
    return 8 * np.finfo(float).eps / h * np.abs(qd).sum() * (np.abs(qd) @ m @ np.abs(qd))


@given(q=joint_angles(), qd=joint_speeds(), payload=payloads())
@pytest.mark.slow
def test_coriolis_from_lagrangian(q, qd, payload):
    """h_i = sum_jk (dM_ij/dq_k - 1/2 dM_jk/dq_i) qd_j qd_k (Christoffel form) from M alone."""
    robot = _robot(payload)
    dm = _dm_dq(robot, q)
    expected = np.einsum("kij,j,k->i", dm, qd, qd) - 0.5 * np.einsum("ijk,j,k->i", dm, qd, qd)
    h = nnsmc.bias_torque(robot, q, qd) - nnsmc.gravity_torque(robot, q)
    floor = 1e-6 + _fd_roundoff(robot, q, qd)      # the finite differences' own error
    assert close_rel(h, expected, 1e-6, floor), (h, expected)
    # power balance: qd . h = 1/2 qd^T Mdot qd
    m_dot = np.einsum("kij,k->ij", dm, qd)
    assert qd @ h == pytest.approx(0.5 * qd @ m_dot @ qd, rel=1e-6, abs=floor)


@given(q=joint_angles(), qd=joint_speeds())
def test_bias_is_quadratic_in_velocity(q, qd):
    h1 = nnsmc.bias_torque(ROBOT, q, qd) - nnsmc.gravity_torque(ROBOT, q)
    h2 = nnsmc.bias_torque(ROBOT, q, 2.0 * qd) - nnsmc.gravity_torque(ROBOT, q)
    hm = nnsmc.bias_torque(ROBOT, q, -qd) - nnsmc.gravity_torque(ROBOT, q)
    assert close_rel(h2, 4.0 * h1, 1e-9, 1e-9)
    assert close_rel(hm, h1, 1e-9, 1e-9)


def test_kinetic_energy_is_quadratic_form():
    q = np.array([0.4, 0.2, -0.7])
    qd = np.array([0.5, -1.0, 2.0])
    assert kinetic_energy(ROBOT, q, qd) == pytest.approx(0.5 * qd @ nnsmc.mass_matrix(ROBOT, q) @ qd,
                                                         rel=1e-14)


# --- friction -------------------------------------------------------------------------------------

@given(qd=joint_speeds())
def test_friction_odd_and_opposing_motion(qd):
    f = nnsmc.friction_torque(ROBOT, qd)
    np.testing.assert_array_equal(nnsmc.friction_torque(ROBOT, -qd), -f)
    assert np.all(f * qd >= 0.0)  # the torque it takes to overcome friction has the sign of the motion
    assert np.all((f == 0.0) == (qd == 0.0))
    viscous = np.array([j.viscous_Nms for j in ROBOT.joints])
    coulomb = np.array([j.coulomb_Nm for j in ROBOT.joints])
    np.testing.assert_allclose(f, viscous * qd + coulomb * np.tanh(qd / ROBOT.coulomb_smoothing_rad_s),
                               rtol=1e-14, atol=1e-14)


def test_friction_free_robot_has_no_friction():
    np.testing.assert_array_equal(nnsmc.friction_torque(ROBOT.without_friction(), np.array([1.0, -2.0, 3.0])),
                                  np.zeros(3))


def test_public_functions_reject_bad_shapes():
    with pytest.raises(nnsmc.ConfigError, match="q"):
        nnsmc.mass_matrix(ROBOT, np.zeros(2))
    with pytest.raises(nnsmc.ConfigError, match="qd"):
        nnsmc.bias_torque(ROBOT, np.zeros(3), np.array([0.0, np.nan, 0.0]))
    with pytest.raises(nnsmc.ConfigError, match="tau"):
        nnsmc.forward_dynamics(ROBOT, np.zeros(3), np.zeros(3), np.zeros(4))


# --- BUG: a zero-mass payload with inertia ------------------------------------------------------

def test_zero_mass_payload_inertia_is_either_rejected_or_modelled():
    # BUG (fails at commit b7e93cd, the foundation; passes once fixed):
    # robot.py RobotArrays merges the payload only `if m_p > 0.0` (Robot.arrays, line ~219), so a
    # Payload(mass_kg=0, inertia_kgm2=nonzero) -- which Payload's validation accepts -- has its inertia
    # silently dropped by the analytic dynamics while to_mjcf writes it to MuJoCo: the two engines then
    # disagree by the whole payload inertia. Fix: reject a nonzero inertia with zero mass in
    # Payload.__post_init__ (a massless body has no inertia), or merge whenever the inertia is nonzero.
    inertia = (0.05, 0.05, 0.05, 0.0, 0.0, 0.0)
    try:
        robot = ROBOT.with_payload(nnsmc.Payload(0.0, inertia))
    except nnsmc.ConfigError:
        return  # rejecting it is a valid fix
    q = np.array([0.3, -0.5, 1.1])
    model, data = mujoco_model(robot)
    mujoco_forward(model, data, q, np.zeros(3))
    m_ref = np.zeros((3, 3))
    mujoco.mj_fullM(model, data, m_ref)
    assert close_rel(nnsmc.mass_matrix(robot, q), m_ref, RTOL)


@given(q=joint_angles())
def test_mass_matrix_equals_the_newton_euler_unit_acceleration_columns(q):
    from nnsmc.model.dynamics_kernels import rnea

    robot = ROBOT.with_payload(nnsmc.Payload(4.0, (0.02, 0.025, 0.03, 0.001, 0.0, 0.002)))
    a = robot.arrays
    # the kernels take joint tuples
    columns = np.column_stack([rnea(a, tuple(q), (0.0,) * 3, tuple(e), np.zeros(3)) for e in np.eye(3)])
    np.testing.assert_allclose(nnsmc.mass_matrix(robot, q), columns, rtol=0, atol=1e-12)
