"""The kernels on serial chains of 1, 2, 4 and 7 joints (random placements, rotations, axes,
prismatic joints, payloads) against MuJoCo built from the same chain (to_mjcf), and the invariants:
M symmetric positive definite, the inverse of forward dynamics, energy conserved, the Jacobian by
differences. The kernels compile once per joint count, so the counts are few; 2, 3 and 7 are also
the built-in arms' (test_robots.py), and the code path is the same for every count."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from _helpers import box_inertias, close_rel, mujoco_forward, mujoco_model, rotation_from_quaternion
from hypothesis import given, settings
from hypothesis import strategies as st

import nnsmc
from nnsmc.model.dynamics import kinetic_energy, potential_energy
from nnsmc.model.robots import random_chain
from nnsmc.sim.integrators import _integrate_held

pytestmark = pytest.mark.slow  # generated chains against MuJoCo and Pinocchio

RTOL = 1e-9
JOINT_COUNTS = (1, 2, 4, 7)


def _point(draw, size_m: float) -> list[float]:
    """A random point within size_m of the origin; coordinates below 1e-3 m are zero (MuJoCo's
    compiler rounds tiny positions away: not what these tests check)."""
    return [x if abs(x) >= 1e-3 else 0.0 for x in (draw(st.floats(-size_m, size_m)) for _ in range(3))]


def _unit(draw) -> np.ndarray:
    """A random unit axis; components below 1e-3 are zero (MuJoCo's compiler rounds an axis's tiny
    components away, which moves a prismatic tip by up to that much: not what these tests check)."""
    v = np.array([draw(st.floats(-1.0, 1.0)) for _ in range(3)])
    v[np.abs(v) < 1e-3] = 0.0
    return v / np.linalg.norm(v) if np.linalg.norm(v) > 0.1 else np.array([0.0, 0.0, 1.0])


@st.composite
def chains(draw, prismatic: bool = True):
    """A random serial arm of JOINT_COUNTS joints: each joint placed anywhere within 0.4 m, turned by
    a random rotation, about (or, sometimes, along) a random axis; each link a box of 0.5-8 kg off its
    joint."""
    n = draw(st.sampled_from(JOINT_COUNTS))
    links, joints = [], []
    for i in range(n):
        mass = draw(st.floats(0.5, 8.0))
        com = _point(draw, 0.2)
        links.append(nnsmc.RigidBody(mass, com, draw(box_inertias(mass))))
        quat = np.array([draw(st.floats(-1.0, 1.0)) for _ in range(4)])
        rotation = rotation_from_quaternion(quat if np.linalg.norm(quat) > 0.1 else np.array([1.0, 0, 0, 0]))
        kind = "prismatic" if prismatic and i > 0 and draw(st.integers(0, 4)) == 0 else "revolute"
        joints.append(nnsmc.Joint(draw(st.floats(0.0, 0.2)), draw(st.floats(0.0, 3.0)), 0.0, 100.0, 5.0,
                                  (-0.5, 0.5) if kind == "prismatic" else (-3.0, 3.0),
                                  origin_m=_point(draw, 0.4), axis=_unit(draw),
                                  rotation=rotation.ravel(), kind=kind))
    tip = _point(draw, 0.3)
    payload = draw(st.one_of(st.just(0.0), st.floats(0.1, 5.0)))
    return nnsmc.Robot(links, joints, tip).with_payload(payload)


@st.composite
def chain_states(draw, **kwargs):
    robot = draw(chains(**kwargs))
    n = robot.n_joints
    lim = robot.position_limits_rad
    q = np.array([draw(st.floats(float(lo), float(hi))) for lo, hi in lim])
    qd = np.array([draw(st.floats(-3.0, 3.0)) for _ in range(n)])
    return robot, q, qd


@given(state=chain_states())
@settings(max_examples=60, deadline=None)
def test_mass_matrix_bias_and_gravity_match_mujoco(state):
    robot, q, qd = state
    n = robot.n_joints
    model, data = mujoco_model(robot)
    mujoco_forward(model, data, q, qd)
    m_ref = np.zeros((n, n))
    mujoco.mj_fullM(model, data, m_ref)
    m = nnsmc.mass_matrix(robot, q)
    assert close_rel(m, m_ref, RTOL), (m, m_ref)
    np.testing.assert_array_equal(m, m.T)
    assert np.linalg.eigvalsh(m).min() > 0.0
    assert close_rel(nnsmc.bias_torque(robot, q, qd), data.qfrc_bias, RTOL)
    mujoco_forward(model, data, q, np.zeros(n))
    assert close_rel(nnsmc.gravity_torque(robot, q), data.qfrc_bias, RTOL)


@given(state=chain_states(), data=st.data())
@settings(max_examples=40, deadline=None)
def test_forward_dynamics_inverts_inverse_dynamics(state, data):
    robot, q, qd = state
    qdd = np.array([data.draw(st.floats(-50.0, 50.0)) for _ in range(robot.n_joints)])
    tau = nnsmc.inverse_dynamics(robot, q, qd, qdd)
    assert close_rel(nnsmc.forward_dynamics(robot, q, qd, tau), qdd, 1e-8, 1e-9)


@given(state=chain_states())
@settings(max_examples=40, deadline=None)
def test_tip_jacobian_is_the_derivative_of_the_tip(state):
    robot, q, _ = state
    h = 1e-6
    columns = [(nnsmc.tip_position(robot, q + h * e) - nnsmc.tip_position(robot, q - h * e)) / (2 * h)
               for e in np.eye(robot.n_joints)]
    np.testing.assert_allclose(nnsmc.tip_jacobian(robot, q), np.column_stack(columns), atol=1e-7)


@given(state=chain_states())
@settings(max_examples=40, deadline=None)
def test_tip_matches_mujoco(state):
    robot, q, qd = state
    model, data = mujoco_model(robot)
    mujoco_forward(model, data, q, qd)
    np.testing.assert_allclose(nnsmc.tip_position(robot, q), data.site("tip").xpos, atol=1e-12)


@pytest.mark.parametrize("n", JOINT_COUNTS)
def test_unforced_frictionless_chain_conserves_energy(n):
    robot = random_chain(n, seed=1).without_friction()
    q = np.linspace(-1.0, 1.0, n) * 0.8
    qd = np.linspace(2.0, -1.5, n)
    energy = [kinetic_energy(robot, q, qd) + potential_energy(robot, q)]
    for _ in range(100):                    # 10 s in steps of 0.1 s, 0.5 ms RK4 substeps
        q, qd = _integrate_held(robot.arrays, q, qd, np.zeros(n), 0.1, 200)
        energy.append(kinetic_energy(robot, q, qd) + potential_energy(robot, q))
    energy = np.array(energy)
    assert np.all(np.isfinite(energy))
    assert np.max(np.abs(energy - energy[0])) <= 1e-6 * max(abs(energy[0]), kinetic_energy(robot, q, qd))


def test_a_wrong_inertia_is_caught_by_the_comparison():
    """The comparison above can fail: a chain whose MuJoCo twin has another link inertia disagrees."""
    robot = random_chain(4, seed=11)
    links = list(robot.links)
    links[2] = nnsmc.RigidBody(links[2].mass_kg * 1.01, links[2].com_m, links[2].inertia_kgm2)
    other = nnsmc.Robot(links, robot.joints, robot.tip_m, payload=robot.payload)
    q = np.full(4, 0.3)
    model, data = mujoco_model(other)
    mujoco_forward(model, data, q, np.zeros(4))
    assert not close_rel(nnsmc.gravity_torque(robot, q), data.qfrc_bias, RTOL)
