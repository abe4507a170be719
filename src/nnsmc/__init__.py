"""nnsmc: neural-network sliding-mode control of any fixed-base serial robot arm, simulated (built-in
arms, URDF or MJCF files, generated arms; the paper's direct-drive 3-DOF arm by default)."""

from ._gym_registration import register_env
from .analysis.result import Result
from .controllers import Controller, controller_names, make_controller, register_controller
from .errors import ConfigError, NnsmcError
from .model.dynamics import (
    bias_torque,
    forward_dynamics,
    friction_torque,
    gravity_torque,
    inverse_dynamics,
    mass_matrix,
)
from .model.kinematics import inverse_kinematics, tip_jacobian, tip_position
from .model.mjcf import to_mjcf
from .model.robot import Geometry, Joint, Payload, RigidBody, Robot
from .model.robots import builtin_robot, default_robot, load_robot, robot_names
from .model.verification import verify_against_engines
from .sim.plant import AnalyticPlant, Plant
from .sim.plants import plant_names, register_plant
from .sim.scenarios import Disturbance, PayloadChange, Scenario, register_scenario, scenario, scenario_names
from .sim.sensors import SensorConfig
from .sim.simulation import simulate
from .sim.trajectory import PTPMove, Trajectory

__version__ = "0.1.0"

register_env()      # nnsmc/ArmPayload-v0 for gymnasium.make, when Gymnasium is installed (nnsmc.envs)


def __getattr__(name: str):
    """`nnsmc.MuJoCoPlant` and `nnsmc.sweep`, imported on first use (MuJoCo, and pandas for sweeps,
    take a while to load)."""
    if name == "MuJoCoPlant":
        from .sim.mujoco_plant import MuJoCoPlant

        return MuJoCoPlant
    if name == "sweep":
        from .studies.sweeps.run import sweep

        return sweep
    raise AttributeError(f"module 'nnsmc' has no attribute {name!r}")


__all__ = [
    "AnalyticPlant", "ConfigError", "Controller", "Disturbance", "Geometry", "Joint", "MuJoCoPlant", "NnsmcError",
    "PTPMove", "Payload", "PayloadChange", "Plant", "Result", "RigidBody", "Robot", "Scenario",
    "SensorConfig", "Trajectory", "bias_torque", "builtin_robot", "controller_names",
    "default_robot", "forward_dynamics", "friction_torque", "gravity_torque", "inverse_dynamics",
    "inverse_kinematics", "load_robot", "make_controller", "mass_matrix", "plant_names", "register_controller",
    "register_plant", "register_scenario", "robot_names", "scenario", "scenario_names", "simulate", "sweep",
    "tip_jacobian", "tip_position",
    "to_mjcf", "verify_against_engines",
]
