"""The built-in arms (robots.py): the solids the direct-drive arm is assembled from, checked against
MuJoCo's own inertia computation, and every built-in arm's dynamics checked against MuJoCo, for
symmetry, positive definiteness and energy conservation."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest
from _helpers import close_rel, mujoco_forward, mujoco_model

import nnsmc
from nnsmc.model.dynamics import kinetic_energy, potential_energy
from nnsmc.model.robots import DirectDriveMotor, Solid, aluminium_tube, hollow_cylinder, rigid_body
from nnsmc.sim.integrators import _integrate_held

ROBOTS = nnsmc.robot_names()


def _mujoco_cylinder_inertia(mass: float, radius: float, length: float, axis: str) -> np.ndarray:
    """Principal inertia MuJoCo computes from a solid cylinder geom along `axis`."""
    fromto = {"x": f"{-length / 2} 0 0 {length / 2} 0 0", "y": f"0 {-length / 2} 0 0 {length / 2} 0",
              "z": f"0 0 {-length / 2} 0 0 {length / 2}"}[axis]
    model = mujoco.MjModel.from_xml_string(
        f'<mujoco><worldbody><body><freejoint/><geom type="cylinder" fromto="{fromto}" size="{radius}" '
        f'mass="{mass}"/></body></worldbody></mujoco>')
    quat = model.body_iquat[1]
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, quat)
    rot = rot.reshape(3, 3)
    return rot @ np.diag(model.body_inertia[1]) @ rot.T


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_solid_cylinder_inertia_equals_mujocos(axis):
    ours = hollow_cylinder(3.0, 0.07, 0.0, 0.4, (0.0, 0.0, 0.0), axis).inertia_kgm2
    np.testing.assert_allclose(ours, _mujoco_cylinder_inertia(3.0, 0.07, 0.4, axis), rtol=1e-9, atol=1e-12)


def test_hollow_cylinder_is_the_outer_solid_less_the_core():
    ro, ri, length, density = 0.05, 0.04, 0.3, 2700.0
    solid = lambda r: hollow_cylinder(density * np.pi * r * r * length, r, 0.0, length, (0, 0, 0), "x")
    hollow = aluminium_tube(2 * ro, ro - ri, (-length / 2, 0.0, 0.0), "x", length)
    np.testing.assert_allclose(hollow.mass_kg, solid(ro).mass_kg - solid(ri).mass_kg, rtol=1e-12)
    np.testing.assert_allclose(hollow.inertia_kgm2, solid(ro).inertia_kgm2 - solid(ri).inertia_kgm2, rtol=1e-9)
    np.testing.assert_allclose(hollow.com_m, 0.0, atol=1e-15)


def test_rigid_body_merges_solids_by_the_parallel_axis_theorem():
    a = Solid(2.0, np.array([0.1, 0.0, 0.0]), np.diag([0.01, 0.02, 0.03]))
    b = Solid(1.0, np.array([0.4, 0.2, 0.0]), np.diag([0.005, 0.005, 0.005]))
    body = rigid_body([a, b])
    com = (2.0 * a.com_m + 1.0 * b.com_m) / 3.0
    assert body.mass_kg == pytest.approx(3.0)
    np.testing.assert_allclose(body.com_m, com, rtol=1e-14)
    # inertia about the origin is additive: I_o = sum(I_c + m (|r|^2 1 - r r^T)) with r from the origin
    about_origin = lambda m, c, i: i + m * (c @ c * np.eye(3) - np.outer(c, c))
    np.testing.assert_allclose(about_origin(3.0, com, body.inertia_matrix),
                               about_origin(2.0, a.com_m, a.inertia_kgm2) + about_origin(1.0, b.com_m, b.inertia_kgm2),
                               rtol=1e-12)


def test_motor_sizing_follows_its_rule():
    m = DirectDriveMotor(160.0)
    assert m.mass_kg == pytest.approx(160.0 / DirectDriveMotor.TORQUE_PER_KG)
    assert m.diameter_m == pytest.approx(0.16 * (160.0 / 60.0) ** (1 / 3))
    rotor = m.rotor((0.0, 0.0, 0.0), "y")
    assert rotor.inertia_kgm2[1, 1] == pytest.approx(m.rotor_inertia_kgm2)
    assert rotor.mass_kg + m.stator((0, 0, 0), "y").mass_kg == pytest.approx(m.mass_kg)


def test_direct_drive_arm_carries_each_motor_at_its_joint():
    dd, puma = nnsmc.builtin_robot("direct-drive"), nnsmc.builtin_robot("puma560")
    assert all(j.rotor_inertia_kgm2 == 0.0 for j in dd.joints)      # rotors are solids of their links
    elbow_stator = DirectDriveMotor(60.0).stator((0, 0, 0), "y").mass_kg
    upper = dd.links[1]
    # the elbow stator rides at the end of the upper arm: the upper arm's centre is pulled outwards
    assert upper.mass_kg > elbow_stator and upper.com_m[0] > 0.4 * dd.geometry.upper_arm_m
    # no counterweight: the unloaded forearm is heavier about the elbow than the Puma-derived one,
    # so the paper's payload multiplies the elbow inertia far less
    q = np.ones(3)
    payload = nnsmc.sim.scenarios.payload_for_load_fraction(dd, q, 0.8)
    ratio = lambda r: nnsmc.mass_matrix(r.with_payload(payload), q)[2, 2] / nnsmc.mass_matrix(r, q)[2, 2]
    assert ratio(dd) < 10.0 < 18.0 < ratio(puma)


def _states(robot: nnsmc.Robot, rng: np.random.Generator, count: int):
    """count random (q, qd) inside the robot's position limits, |qd| within its speed limits."""
    limits = robot.position_limits_rad
    for _ in range(count):
        yield rng.uniform(limits[:, 0], limits[:, 1]), rng.uniform(-1.0, 1.0, robot.n_joints) * robot.speed_limits_rad_s


@pytest.mark.parametrize("name", ROBOTS)
def test_every_builtin_arm_agrees_with_mujoco_and_is_physical(name):
    rng = np.random.default_rng(0)
    for payload in (0.0, 2.5):
        robot = nnsmc.builtin_robot(name).with_payload(payload)
        n = robot.n_joints
        model, data = mujoco_model(robot)
        for q, qd in _states(robot, rng, 20):
            mujoco_forward(model, data, q, qd)
            m_ref, bias_ref = np.zeros((n, n)), np.zeros(n)
            mujoco.mj_fullM(model, data, m_ref)
            mujoco.mj_rne(model, data, 0, bias_ref)
            m = nnsmc.mass_matrix(robot, q)
            np.testing.assert_array_equal(m, m.T)
            assert np.linalg.eigvalsh(m).min() > 0
            assert close_rel(m, m_ref, 1e-9), (m, m_ref)
            assert close_rel(nnsmc.bias_torque(robot, q, qd), bias_ref, 1e-9)


@pytest.mark.parametrize("name", ROBOTS)
def test_every_builtin_arm_agrees_with_pinocchio(name, tmp_path):
    """M, h + g and G against Pinocchio (and MuJoCo) built by their own parsers from the arm's MJCF
    (the package's file, or to_mjcf for the arms defined in Python), to 1e-9."""
    robot = nnsmc.builtin_robot(name)
    path = tmp_path / f"{name}.xml"
    path.write_text(nnsmc.to_mjcf(robot))
    worst = nnsmc.verify_against_engines(robot, path, n_states=20, rtol=1e-9)
    assert {"Pinocchio M(q)", "Pinocchio bias h+g", "Pinocchio gravity torque"} <= set(worst)
    assert max(worst.values()) < 1e-9


@pytest.mark.parametrize("name", ROBOTS)
def test_every_builtin_arm_conserves_energy_unforced_and_frictionless(name):
    robot = nnsmc.builtin_robot(name).without_friction().with_payload(1.0)
    energy = lambda q, qd: kinetic_energy(robot, q, qd) + potential_energy(robot, q)
    start, goal = nnsmc.sim.scenarios.reference_poses(robot)
    q, qd = (start + goal) / 2, np.linspace(1.0, -1.5, robot.n_joints)
    e0, drift = energy(q, qd), 0.0
    for _ in range(500):                                  # 10 s in 20 ms chunks
        q, qd = _integrate_held(robot.arrays, q, qd, np.zeros(robot.n_joints), 0.02, 40)
        drift = max(drift, abs(energy(q, qd) - e0))
    assert drift <= 1e-6 * max(abs(e0), kinetic_energy(robot, q, qd))


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("load_torque", ["payload", "total"])
def test_paper_payload_loads_the_most_loaded_motor_to_the_fraction(name, load_torque):
    """Eq. reading of "80 % of the maximal torque on the robot tip": the payload's own gravity torque,
    or the payload's plus the arm's, is 80 % of the motor limit at the most loaded joint, at most
    80 % at the others, at the goal pose of the paper scenario."""
    robot = nnsmc.builtin_robot(name)
    q = nnsmc.sim.scenarios.reference_poses(robot)[1]
    mass = nnsmc.sim.scenarios.payload_for_load_fraction(robot, q, 0.8, load_torque)
    arm = nnsmc.gravity_torque(robot, q)
    payload_torque = nnsmc.gravity_torque(robot.with_payload(mass), q) - arm
    load = np.abs(payload_torque + (arm if load_torque == "total" else 0.0)) / robot.torque_limits_Nm
    assert load.max() == pytest.approx(0.8, rel=1e-12)
    scen = nnsmc.scenario("paper", robot=robot, load_torque=load_torque)
    rated = robot.rated_payload_kg
    assert scen.payload_changes[0].payload.mass_kg == pytest.approx(mass if rated is None else min(mass, rated))


@pytest.mark.parametrize("name", ROBOTS)
def test_on_other_arms_the_payload_keeps_every_joint_within_its_share_along_the_reference(name):
    """load_torque "reference" (the default on every arm but the paper's): carried along the whole
    reference, the payload keeps every joint's torque (gravity plus the move, Eq. 1) within 80 % of
    its limit, and at some pose one joint is at the 80 %; a tenth of a gram more breaks it."""
    robot = nnsmc.builtin_robot(name)
    scen = nnsmc.scenario("paper", robot=robot, load_torque="reference")
    rated = robot.rated_payload_kg
    try:
        mass = nnsmc.sim.scenarios.payload_along_reference(robot, scen.trajectory, 0.8)
    except nnsmc.sim.scenarios.MoveTooFast:     # the fr3's own move takes 80 % of joint 2's limit: sized at rest
        at_rest = nnsmc.sim.scenarios.payload_along_reference(robot, scen.trajectory, 0.8, rest_only=True)
        assert "so the move is left out" in scen.payload_rule
        expected = at_rest if rated is None else min(at_rest, rated)
        assert scen.payload_changes[0].payload.mass_kg == pytest.approx(expected)
        return
    t = np.linspace(0.0, scen.trajectory.end_s, 400)

    def load(m):
        return max(np.max(np.abs(nnsmc.inverse_dynamics(robot.with_payload(m), *pose)) / robot.torque_limits_Nm)
                   for pose in zip(*scen.trajectory.sample(t)))

    assert load(mass) == pytest.approx(0.8, rel=1e-9)
    assert load(mass + 1e-4) > 0.8
    assert scen.payload_changes[0].payload.mass_kg == pytest.approx(mass if rated is None else min(mass, rated))


def test_a_move_the_arm_alone_takes_most_of_a_limit_for_is_left_out_of_the_sizing():
    """A move as fast as the speed limits allow takes more than 80 % of the waist's limit on the
    Puma560-derived arm by itself: the payload is sized at the rest at the goal, where it is put on,
    which is the static reading at the goal pose, and the rule says so."""
    puma = nnsmc.builtin_robot("puma560")
    fast = nnsmc.scenario("ptp", robot=puma, move_duration_s=None)
    at_rest = nnsmc.sim.scenarios.payload_for_load_fraction(puma, np.ones(3), 0.8, "total")
    assert fast.payload_changes[0].payload.mass_kg == pytest.approx(at_rest, rel=1e-9)
    assert "at rest at the goal" in fast.payload_rule and "waist" in fast.payload_rule
    assert "along the reference (gravity plus the move" in nnsmc.scenario("ptp", robot=puma).payload_rule


def test_the_paper_arm_keeps_the_paper_reading_and_other_arms_their_rule_and_rating():
    sized = {name: nnsmc.scenario("paper", robot=nnsmc.builtin_robot(name)) for name in ROBOTS}
    assert sized["direct-drive"].payload_changes[0].payload.mass_kg == pytest.approx(9.859, abs=1e-3)
    assert "the paper's reading" in sized["direct-drive"].payload_rule
    assert all("load_torque = 'reference'" in sized[n].payload_rule for n in ROBOTS if n != "direct-drive")
    panda = nnsmc.builtin_robot("panda")
    assert panda.rated_payload_kg == 3.0
    assert max(c.payload.mass_kg for c in sized["panda"].payload_changes) <= 3.0
    with pytest.warns(nnsmc.errors.NnsmcWarning, match="exceeds the arm's rated payload of 3 kg"):
        given = nnsmc.scenario("paper", robot=panda, payload_kg=5.0)      # a payload given is used as given
    assert given.payload_changes[0].payload.mass_kg == 5.0 and given.payload_rule == "payload_kg given"
    assert nnsmc.scenario("ptp", robot=nnsmc.builtin_robot("direct-drive")).payload_changes[0].payload.mass_kg == 5.0


@pytest.mark.parametrize("name", ROBOTS)
def test_reference_poses_lie_inside_the_limits_and_move_every_joint(name):
    robot = nnsmc.builtin_robot(name)
    start, goal = nnsmc.sim.scenarios.reference_poses(robot)
    limits = robot.position_limits_rad
    for pose in (start, goal):
        assert np.all(limits[:, 0] < pose) and np.all(pose < limits[:, 1])
    np.testing.assert_allclose(np.abs(goal - start), 1.0)
    if robot.n_joints == 3:
        np.testing.assert_array_equal(start, 0.0)
        np.testing.assert_array_equal(goal, 1.0)      # the paper's move


def test_scenarios_are_sized_from_the_robot_they_are_built_for():
    dd, puma = nnsmc.builtin_robot("direct-drive"), nnsmc.builtin_robot("puma560")
    mass = lambda r: nnsmc.scenario("paper", robot=r).payload_changes[0].payload.mass_kg
    assert mass(dd) == pytest.approx(nnsmc.sim.scenarios.payload_for_load_fraction(dd, np.ones(3), 0.8, "total"))
    assert mass(dd) != pytest.approx(mass(puma))      # the arms' own gravity differs at the elbow
    # the arm's own gravity counts in the "total" reading (the default): a lighter payload
    assert nnsmc.scenario("paper", robot=dd, load_torque="payload").payload_changes[0].payload.mass_kg > mass(dd)
    slow = dd.scaled(mass=1.0)
    slow = replace(slow, joints=tuple(replace(j, speed_limit_rad_s=0.5) for j in slow.joints))
    assert nnsmc.scenario("ptp", robot=slow, move_duration_s=None).trajectory.end_s > \
        nnsmc.scenario("ptp", robot=puma, move_duration_s=None).trajectory.end_s
    with pytest.raises(nnsmc.ConfigError, match="load_torque must be one of"):
        nnsmc.scenario("paper", robot=dd, load_torque="arm")


@pytest.mark.parametrize("name", ROBOTS)
def test_a_robots_repr_is_one_short_line_naming_the_arm_and_its_joints(name):
    robot = nnsmc.builtin_robot(name)
    text = repr(robot)
    assert len(text) < 300 and "\n" not in text
    assert name in text and f"{robot.n_joints} joints" in text
    assert ("file sha256 " + robot.source[:8] in text) == bool(robot.source)
    held = repr(robot.with_payload(2.5))
    assert "payload 2.5 kg" in held and "payload" not in text
    prismatic = replace(robot.joints[-1], kind="prismatic", position_limits_rad=(-0.1, 0.1))
    assert f"{robot.n_joints} joints {'R' * (robot.n_joints - 1)}P," in repr(
        replace(robot, joints=(*robot.joints[:-1], prismatic)))
