"""MuJoCo as a second plant: the same loop, controllers and metrics; the two plants agree."""

from __future__ import annotations

from dataclasses import dataclass, replace

import mujoco
import numpy as np
import pytest

import nnsmc
from nnsmc.controllers.base import Controller
from nnsmc.controllers.pd import PDController, PDOptions
from nnsmc.sim.mujoco_plant import MuJoCoPlant
from nnsmc.sim.scenarios import Scenario
from nnsmc.sim.trajectory import Trajectory
from nnsmc.studies.configuration import ExperimentConfig
from nnsmc.studies.running import run_experiments

ROBOT = nnsmc.default_robot()
# the two friction models made equivalent: no Coulomb term (tanh here, frictionloss in MuJoCo)
VISCOUS_ONLY = replace(ROBOT, joints=tuple(replace(j, coulomb_Nm=0.0) for j in ROBOT.joints))


def _bias(plant: MuJoCoPlant, q: np.ndarray) -> np.ndarray:
    plant.data.qpos[:] = q
    plant.data.qvel[:] = 0.0
    mujoco.mj_forward(plant.model, plant.data)
    return plant.data.qfrc_bias.copy()


def test_pd_runs_on_both_plants_agree():
    """Same scenario (PTP, payload step, a disturbance), same PD: joint angles within 1e-8 rad for 4 s."""
    scen = replace(nnsmc.scenario("ptp", duration_s=4.0, payload_time_s=2.0),
                   disturbances=(nnsmc.Disturbance(2.5, 2.8, (30.0, -20.0, 8.0)),))
    runs = [nnsmc.simulate(VISCOUS_ONLY, nnsmc.make_controller("pd", VISCOUS_ONLY), scen, plant=plant)
            for plant in (MuJoCoPlant(VISCOUS_ONLY, coulomb=False), None)]
    assert runs[0].meta["plant"] == "mujoco" and runs[1].meta["plant"] == "analytic"
    assert np.abs(runs[0].q - runs[1].q).max() < 1e-8
    assert np.abs(runs[0].tip_error - runs[1].tip_error).max() < 1e-8
    assert runs[0].tip_error[-1] > 1e-3    # the payload acts on MuJoCo's arm too (PD leaves a sag)


@pytest.mark.parametrize("payload", [nnsmc.Payload(5.0), nnsmc.Payload(3.0, (0.02, 0.03, 0.04, 0.004, 0.0, -0.002))])
def test_payload_change_changes_mujoco_dynamics_by_the_expected_amount(payload):
    plant = MuJoCoPlant(ROBOT)
    q = np.array([0.4, 1.0, 1.0])
    plant.reset(q, np.zeros(3))
    before = _bias(plant, q)
    plant.set_payload(payload)
    after = _bias(plant, q)
    expected = nnsmc.gravity_torque(ROBOT.with_payload(payload), q) - nnsmc.gravity_torque(ROBOT, q)
    np.testing.assert_allclose(after - before, expected, rtol=1e-10, atol=1e-10)
    m = np.zeros((3, 3))
    mujoco.mj_fullM(plant.model, plant.data, m)
    np.testing.assert_allclose(m, nnsmc.mass_matrix(ROBOT.with_payload(payload), q), rtol=1e-10, atol=1e-10)
    plant.set_payload(nnsmc.Payload())
    np.testing.assert_allclose(_bias(plant, q), before, rtol=1e-12, atol=1e-12)


@pytest.mark.slow
def test_reproduce_config_on_mujoco_writes_the_same_schema(tmp_path):
    config = ExperimentConfig("dnnsmc", scenario={"name": "paper", "n_changes": 1, "duration_s": 9.0},
                              plant={"name": "mujoco"})
    summary = run_experiments([config], tmp_path)
    assert summary["plant"] == "mujoco"
    entry = summary["controllers"]["dnnsmc"]
    assert not entry["diverged"] and entry["steady_state_error_mm"] < 0.1


@pytest.mark.parametrize("spec, match", [({"name": "mujoco", "timestep": 1}, r"unknown option\(s\) \['timestep'\]"),
                                         ({"name": "mujoco", "substeps": 0}, "substeps must be an integer")])
def test_bad_mujoco_plant_options(tmp_path, spec, match):
    with pytest.raises(nnsmc.ConfigError, match=match):
        run_experiments([ExperimentConfig("pd", plant=spec)], tmp_path)


def test_a_model_mujoco_cannot_compile_is_a_clear_error(monkeypatch, tmp_path):
    import nnsmc.sim.mujoco_plant as mp

    monkeypatch.setattr(mp, "to_mjcf", lambda robot, **kw: "<mujoco><worldbody><body></mujoco>")
    with pytest.raises(nnsmc.ConfigError, match="MuJoCo could not compile"):
        MuJoCoPlant(ROBOT)
    with pytest.raises(nnsmc.ConfigError, match="MuJoCo could not compile"):
        run_experiments([ExperimentConfig("pd", plant={"name": "mujoco"})], tmp_path / "out")
    assert not (tmp_path / "out").exists()


# --- the MuJoCo engine (_mujoco_loop.py) against the Python loop -------------------------------

RECORD = ("q", "qd", "q_meas", "qd_meas", "tau_cmd", "tau", "tip", "payload_kg")


def _both_engines(robot, controller, scen, **options):
    """The same run by the Python loop and by the MuJoCo engine (what "auto" picks on this plant)."""
    return [nnsmc.simulate(robot, controller, scen, plant=MuJoCoPlant(robot.with_payload(scen.initial_payload)),
                           engine=engine, **options) for engine in ("python", "auto")]


def _assert_same_record(reference, fast):
    assert (reference.meta["engine"], fast.meta["engine"]) == ("python", "mujoco")
    assert (fast.meta["status"], fast.meta["message"]) == (reference.meta["status"], reference.meta["message"])
    for name in RECORD:
        np.testing.assert_array_equal(getattr(fast, name), getattr(reference, name), err_msg=name)


class _PythonPD(PDController):
    """PD without its compiled step: the MuJoCo engine calls it from Python."""

    name = "pd-python-test"

    def compiled(self):
        return None


@pytest.mark.parametrize("name, sensor", [("cnnsmc", nnsmc.SensorConfig(noise_counts=2.0)),   # compiled steps
                                          ("pd", nnsmc.SensorConfig(mode="ideal")),
                                          ("ctc", nnsmc.SensorConfig()),
                                          ("smc", nnsmc.SensorConfig(noise_counts=2.0)),
                                          ("adaptive", nnsmc.SensorConfig()),
                                          ("pd-python-test", nnsmc.SensorConfig())])        # called from Python
def test_mujoco_engine_records_what_the_python_loop_records(name, sensor):
    """Bit for bit, through a payload change and a disturbance, sensor noise included."""
    scen = replace(nnsmc.scenario("ptp", duration_s=1.2, payload_time_s=0.6),
                   disturbances=(nnsmc.Disturbance(0.8, 0.9, (30.0, -20.0, 8.0)),))
    ctrl = _PythonPD(ROBOT, PDOptions()) if name == _PythonPD.name else nnsmc.make_controller(name, ROBOT)
    reference, fast = _both_engines(ROBOT, ctrl, scen, sensor=sensor, seed=4)
    assert reference.completed and np.any(np.diff(reference.payload_kg) != 0.0)
    _assert_same_record(reference, fast)
    assert ("step_time_us" in fast.meta) == (name == _PythonPD.name)      # timed when called from Python


class _Push(Controller):
    """A constant torque on joint 1 (n joints): drives the arm into its position limit."""

    name = "push-test"

    @dataclass(frozen=True)
    class Options:
        torque_Nm: float = 0.0

    def _reset(self):
        pass

    def _step(self, q, qd, q_ref, qd_ref, qdd_ref):
        tau = np.zeros(self.robot.n_joints)
        tau[0] = self.options.torque_Nm
        return tau


@pytest.mark.parametrize("n_joints", [2, 4])
def test_mujoco_engine_stops_where_the_python_loop_stops_for_any_number_of_joints(n_joints):
    joints = tuple(replace(j, name=f"joint{i}") for i, j in enumerate((ROBOT.joints * 2)[:n_joints]))
    robot = replace(ROBOT, links=(ROBOT.links * 2)[:n_joints], joints=joints, geometry=None)
    scen = Scenario(name="hold", duration_s=1.0, trajectory=Trajectory((0.5,) * n_joints))
    reference, fast = _both_engines(robot, _Push(robot, _Push.Options(200.0)), scen,
                                    sensor=nnsmc.SensorConfig(noise_counts=1.0), seed=1, max_tip_error_m=10.0)
    assert reference.meta["status"] == "aborted" and "joint 1 left its position limits" in reference.meta["message"]
    assert reference.q.shape[1] == n_joints
    _assert_same_record(reference, fast)


def test_mujoco_engine_is_refused_for_another_plant():
    with pytest.raises(nnsmc.ConfigError, match="mujoco engine needs a plant that declares it"):
        nnsmc.simulate(ROBOT, nnsmc.make_controller("pd", ROBOT), nnsmc.scenario("hold"), engine="mujoco")
