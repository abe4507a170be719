"""Validation of the robot description and the payload merge into link 3."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from _helpers import ROBOT, box_inertias
from hypothesis import given
from hypothesis import strategies as st

import nnsmc
from nnsmc import ConfigError, Geometry, Joint, Payload, RigidBody

GOOD_INERTIA = (0.1, 0.1, 0.1, 0.0, 0.0, 0.0)
GOOD_JOINT = dict(rotor_inertia_kgm2=0.1, viscous_Nms=1.0, coulomb_Nm=1.0, torque_limit_Nm=100.0,
                  speed_limit_rad_s=5.0, position_limits_rad=(-1.0, 1.0))


def _joint(**changes):
    return Joint(**{**GOOD_JOINT, **changes})


BAD_VALUES = [
    # (what, constructor, a fragment the message must contain: the field's name)
    ("zero link mass", lambda: RigidBody(0.0, (0, 0, 0), GOOD_INERTIA), "mass_kg"),
    ("negative link mass", lambda: RigidBody(-1.0, (0, 0, 0), GOOD_INERTIA), "mass_kg"),
    ("NaN link mass", lambda: RigidBody(float("nan"), (0, 0, 0), GOOD_INERTIA), "mass_kg"),
    ("inf link mass", lambda: RigidBody(float("inf"), (0, 0, 0), GOOD_INERTIA), "mass_kg"),
    ("text link mass", lambda: RigidBody("heavy", (0, 0, 0), GOOD_INERTIA), "mass_kg"),
    ("NaN com", lambda: RigidBody(1.0, (0, float("nan"), 0), GOOD_INERTIA), "com_m"),
    ("com wrong shape", lambda: RigidBody(1.0, (0, 0), GOOD_INERTIA), "com_m"),
    ("inertia wrong shape", lambda: RigidBody(1.0, (0, 0, 0), (0.1, 0.1, 0.1)), "inertia_kgm2"),
    ("inertia negative eigenvalue", lambda: RigidBody(1.0, (0, 0, 0), (0.1, 0.1, -0.1, 0, 0, 0)),
     "inertia_kgm2"),
    ("inertia indefinite by products", lambda: RigidBody(1.0, (0, 0, 0), (0.1, 0.1, 0.1, 0.2, 0, 0)),
     "inertia_kgm2"),
    ("inertia singular", lambda: RigidBody(1.0, (0, 0, 0), (0.1, 0.1, 0.0, 0, 0, 0)), "inertia_kgm2"),
    ("triangle inequality", lambda: RigidBody(1.0, (0, 0, 0), (0.1, 0.1, 0.3, 0, 0, 0)), "triangle"),
    ("inf inertia", lambda: RigidBody(1.0, (0, 0, 0), (0.1, float("inf"), 0.1, 0, 0, 0)), "inertia_kgm2"),
    ("negative payload", lambda: Payload(-0.5), "payload mass_kg"),
    ("NaN payload", lambda: Payload(float("nan")), "payload mass_kg"),
    ("payload inertia indefinite", lambda: Payload(1.0, (0.1, 0.1, -0.1, 0, 0, 0)), "payload inertia_kgm2"),
    ("payload inertia triangle", lambda: Payload(1.0, (0.1, 0.1, 0.3, 0, 0, 0)), "triangle"),
    ("payload inertia wrong shape", lambda: Payload(1.0, (0.1, 0.1)), "payload inertia_kgm2"),
    ("negative rotor", lambda: _joint(rotor_inertia_kgm2=-0.1), "rotor_inertia_kgm2"),
    ("negative viscous", lambda: _joint(viscous_Nms=-1.0), "viscous_Nms"),
    ("NaN coulomb", lambda: _joint(coulomb_Nm=float("nan")), "coulomb_Nm"),
    ("zero torque limit", lambda: _joint(torque_limit_Nm=0.0), "torque_limit_Nm"),
    ("inf speed limit", lambda: _joint(speed_limit_rad_s=float("inf")), "speed_limit_rad_s"),
    ("limits reversed", lambda: _joint(position_limits_rad=(1.0, -1.0)), "position_limits_rad"),
    ("limits equal", lambda: _joint(position_limits_rad=(1.0, 1.0)), "position_limits_rad"),
    ("limits wrong shape", lambda: _joint(position_limits_rad=(-1.0, 0.0, 1.0)), "position_limits_rad"),
    ("limits NaN", lambda: _joint(position_limits_rad=(float("nan"), 1.0)), "position_limits_rad"),
    ("zero upper arm", lambda: Geometry(upper_arm_m=0.0), "upper_arm_m"),
    ("negative forearm", lambda: Geometry(forearm_m=-0.4), "forearm_m"),
    ("NaN shoulder height", lambda: Geometry(shoulder_height_m=float("nan")), "shoulder_height_m"),
    ("two links", lambda: replace(ROBOT, links=ROBOT.links[:2]), "links"),
    ("link not a RigidBody", lambda: replace(ROBOT, links=(ROBOT.links[0], ROBOT.links[1], 5.0)), "links"),
    ("four joints", lambda: replace(ROBOT, joints=ROBOT.joints + ROBOT.joints[:1]), "joints"),
    ("no joints", lambda: replace(ROBOT, links=(), joints=()), "joints"),
    ("axis not unit", lambda: _joint(axis=(0.0, 0.0, 2.0)), "axis"),
    ("axis NaN", lambda: _joint(axis=(0.0, float("nan"), 1.0)), "axis"),
    ("rotation not orthonormal", lambda: _joint(rotation=(1, 0, 0, 0, 2, 0, 0, 0, 1)), "rotation"),
    ("rotation a reflection", lambda: _joint(rotation=(1, 0, 0, 0, 1, 0, 0, 0, -1)), "rotation"),
    ("rotation wrong shape", lambda: _joint(rotation=(1, 0, 0)), "rotation"),
    ("unknown joint kind", lambda: _joint(kind="ball"), "kind"),
    ("tip NaN", lambda: replace(ROBOT, tip_m=(0.0, float("nan"), 0.0)), "tip_m"),
    ("geometry on a 2-joint arm", lambda: replace(ROBOT, links=ROBOT.links[:2], joints=ROBOT.joints[:2]), "geometry"),
    ("payload not a Payload", lambda: replace(ROBOT, payload=3.0), "payload"),
    ("negative gravity", lambda: replace(ROBOT, gravity_m_s2=-9.81), "gravity_m_s2"),
    ("zero coulomb smoothing", lambda: replace(ROBOT, coulomb_smoothing_rad_s=0.0), "coulomb_smoothing_rad_s"),
    ("negative payload via with_payload", lambda: ROBOT.with_payload(-1.0), "payload mass_kg"),
    ("inf payload via with_payload", lambda: ROBOT.with_payload(float("inf")), "payload mass_kg"),
]


@pytest.mark.parametrize("what, build, field", BAD_VALUES, ids=[b[0] for b in BAD_VALUES])
def test_invalid_values_raise_config_error_naming_the_field(what, build, field):
    with pytest.raises(ConfigError) as info:
        build()
    assert field in str(info.value), str(info.value)


def test_config_error_is_a_value_error():
    assert issubclass(ConfigError, ValueError)
    assert issubclass(ConfigError, nnsmc.NnsmcError)


@pytest.mark.parametrize("name", ["direct-drive", "puma560"])
def test_builtin_robots_are_valid_and_documented_values(name):
    r = nnsmc.builtin_robot(name)
    np.testing.assert_array_equal(r.torque_limits_Nm, [220.0, 160.0, 60.0])
    assert r.payload.mass_kg == 0.0
    np.testing.assert_array_equal(r.arrays.gravity, [0.0, 0.0, -9.81])
    np.testing.assert_array_equal(r.tip_m, [0.4318, 0.0, 0.0203])
    # every link inertia is a physical tensor
    for link in r.links:
        eig = np.linalg.eigvalsh(link.inertia_matrix)
        assert eig.min() > 0 and eig[0] + eig[1] >= eig[2]


def test_robot_is_immutable():
    with pytest.raises(Exception):
        ROBOT.gravity_m_s2 = 1.0  # type: ignore[misc]


def _inertia_about_link3_origin(mass, com, inertia):
    return inertia + mass * (com @ com * np.eye(3) - np.outer(com, com))


@given(mass=st.floats(0.01, 20.0), data=st.data())
def test_with_payload_merges_mass_com_and_inertia(mass, data):
    with_inertia = data.draw(st.booleans())
    payload = Payload(mass, data.draw(box_inertias(mass))) if with_inertia else Payload(mass)
    loaded = ROBOT.with_payload(payload)
    base = ROBOT.arrays
    a = loaded.arrays
    tip = np.array(ROBOT.tip_m)
    m3, c3 = base.mass[2], base.com[2]
    assert a.mass[2] == pytest.approx(m3 + mass, rel=1e-15)
    np.testing.assert_allclose(a.com[2], (m3 * c3 + mass * tip) / (m3 + mass), rtol=1e-14, atol=1e-15)
    # links 1 and 2 untouched
    np.testing.assert_array_equal(a.mass[:2], base.mass[:2])
    np.testing.assert_array_equal(a.inertia[:2], base.inertia[:2])
    # the merged inertia, moved to the link-3 origin, is the sum of the two bodies' inertias there
    merged = _inertia_about_link3_origin(a.mass[2], a.com[2], a.inertia[2])
    expected = (_inertia_about_link3_origin(m3, c3, base.inertia[2])
                + _inertia_about_link3_origin(mass, tip, _tensor(payload.inertia_kgm2)))
    np.testing.assert_allclose(merged, expected, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(a.inertia[2], a.inertia[2].T, atol=1e-16)


def _tensor(v):
    return np.array([[v[0], v[3], v[4]], [v[3], v[1], v[5]], [v[4], v[5], v[2]]])


def test_with_payload_accepts_a_float_and_keeps_the_original():
    loaded = ROBOT.with_payload(5.0)
    assert loaded.payload == Payload(5.0)
    forearm = ROBOT.links[2].mass_kg
    assert loaded.arrays.mass[2] == pytest.approx(forearm + 5.0)
    assert ROBOT.payload.mass_kg == 0.0 and ROBOT.arrays.mass[2] == forearm
    unloaded = loaded.with_payload(0.0)
    for x, y in zip(unloaded.arrays, ROBOT.arrays):
        np.testing.assert_array_equal(x, y)


def test_without_friction_only_removes_friction():
    free = ROBOT.without_friction()
    assert all(j.viscous_Nms == 0.0 and j.coulomb_Nm == 0.0 for j in free.joints)
    np.testing.assert_array_equal(free.torque_limits_Nm, ROBOT.torque_limits_Nm)
    np.testing.assert_array_equal(free.arrays.rotor, ROBOT.arrays.rotor)
    np.testing.assert_array_equal(free.arrays.inertia, ROBOT.arrays.inertia)


def test_checked_fields_hold_plain_values_and_errors_name_the_field_or_its_label():
    """Fields set by _validation.checked hold the checked value (a NumPy number a float, a vector a
    tuple of floats); a bad value's error names the field, or the label given (the payload's)."""
    body = RigidBody(np.float32(2.0), np.array([0, 0, 1]), (1, 1, 1, 0, 0, 0))
    assert type(body.mass_kg) is float and body.com_m == (0.0, 0.0, 1.0)
    assert all(type(v) is float for v in (*body.com_m, *body.inertia_kgm2))
    with pytest.raises(ConfigError, match=r"^mass_kg must be > 0.0, got 0.0$"):
        RigidBody(0.0, (0, 0, 0), (1, 1, 1, 0, 0, 0))
    with pytest.raises(ConfigError, match=r"^payload mass_kg must be >= 0.0, got -1.0$"):
        Payload(-1.0)
