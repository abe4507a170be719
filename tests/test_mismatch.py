"""Plant mismatch: the plant's parameters differ from the controllers' nominal model."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

import nnsmc
from nnsmc.cli import main
from nnsmc.sim.scenarios import with_payload_scale
from nnsmc.studies.configuration import ExperimentConfig, Prepared

ROBOT = nnsmc.default_robot()


def test_scaled_robot_scales_inertia_and_friction_not_geometry():
    heavy = ROBOT.scaled(mass=1.3, friction=0.5)
    q, qd = np.array([0.3, 0.9, 1.1]), np.array([0.4, -0.3, 0.2])
    np.testing.assert_allclose(nnsmc.mass_matrix(heavy, q), 1.3 * nnsmc.mass_matrix(ROBOT, q), rtol=1e-12)
    np.testing.assert_allclose(nnsmc.gravity_torque(heavy, q), 1.3 * nnsmc.gravity_torque(ROBOT, q), rtol=1e-12)
    np.testing.assert_allclose(nnsmc.friction_torque(heavy, qd), 0.5 * nnsmc.friction_torque(ROBOT, qd),
                               rtol=1e-12)
    np.testing.assert_array_equal(nnsmc.tip_position(heavy, q), nnsmc.tip_position(ROBOT, q))


def test_payload_scale_scales_every_payload():
    scen = with_payload_scale(nnsmc.scenario("paper"), 0.5)
    masses = [c.payload.mass_kg for c in scen.payload_changes]
    base = [c.payload.mass_kg for c in nnsmc.scenario("paper").payload_changes]
    np.testing.assert_allclose(masses, 0.5 * np.array(base))


def test_the_controller_keeps_the_nominal_model_while_the_plant_changes():
    prep = Prepared(ExperimentConfig("cnnsmc", plant={"name": "analytic", "mass_scale": 1.3}))
    np.testing.assert_allclose(prep.controller.m_hat, nnsmc.mass_matrix(ROBOT, [0.5, 0.5, 0.5]))
    assert prep.plant_robot.links[1].mass_kg == pytest.approx(1.3 * ROBOT.links[1].mass_kg)
    result = prep.run()
    assert result.completed


def test_an_armature_the_model_does_not_know_is_a_mismatch_of_the_command_line():
    from nnsmc.cli.options import _parse_mismatch

    assert _parse_mismatch("mass=1.2,armature=0.3") == {"mass_scale": 1.2, "armature_ratio": 0.3}
    assert _parse_mismatch("armature=0") == {"armature_ratio": 0.0}     # a ratio: none is allowed


@pytest.mark.parametrize("value", ["mass=0", "mass=-1", "friction=nan", "payload=inf", "mass", "speed=2",
                                   "mass=abc", "armature=-0.1", "armature=inf"])
def test_bad_mismatch_exits_2(value, tmp_path):
    result = CliRunner().invoke(main, ["reproduce", "--mismatch", value, "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert "--mismatch" in result.output
    assert not any(tmp_path.iterdir())


def test_bad_mismatch_in_a_config_is_named():
    with pytest.raises(nnsmc.ConfigError, match="mass_scale"):
        Prepared(ExperimentConfig("pd", plant={"name": "analytic", "mass_scale": 0.0}))
