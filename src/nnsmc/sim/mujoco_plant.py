"""MuJoCo as a second, independent plant, built from the robot's `to_mjcf()` (docs/MUJOCO.md).

The motor torque goes through MuJoCo's torque actuators (`ctrl`, limited by their `ctrlrange` to the
motor limits), an external disturbance through `qfrc_applied`; both are held while MuJoCo takes
`substeps` RK4 steps per sample.
Friction is MuJoCo's own: joint damping for the viscous part, frictionloss (a soft dry-friction
constraint) for the Coulomb part. A payload change edits the payload body's mass and inertia in
the compiled model and then recomputes MuJoCo's derived constants (`mj_setConst`).
"""

from __future__ import annotations

import mujoco
import numpy as np

from .._validation import integer, state_vector
from ..errors import ConfigError
from ..model.mjcf import to_mjcf
from ..model.robot import Payload, Robot, inertia_tensor
from .plant import Plant


class MuJoCoPlant(Plant):
    """The arm simulated by MuJoCo, from the robot's to_mjcf() (docs/MUJOCO.md).

    Parameters
    ----------
    robot : Robot
        The true arm, its payload included.
    substeps : int, default 2
        MuJoCo RK4 steps per control sample, >= 1.
    sample_time_s : float, default 0.002
        The loop's sample time, s: MuJoCo's time step is sample_time_s / substeps, and advance takes
        whole multiples of it.
    coulomb : bool, default True
        Model the Coulomb friction as MuJoCo's frictionloss (False: viscous friction alone).

    Raises
    ------
    ConfigError
        If substeps is not an integer >= 1, coulomb is not a bool, or MuJoCo cannot compile the model.
    """

    name = "mujoco"
    options = {"substeps": int, "coulomb": bool}
    engine = "mujoco"

    @classmethod
    def build(cls, robot: Robot, sample_time_s: float, **options) -> MuJoCoPlant:
        return cls(robot, sample_time_s=sample_time_s, **options)

    def __init__(self, robot: Robot, *, substeps: int = 2, sample_time_s: float = 0.002,
                 coulomb: bool = True) -> None:
        self.substeps = substeps = integer("substeps", substeps, low=1)
        if not isinstance(coulomb, bool):
            raise ConfigError(f"coulomb must be true or false, got {coulomb!r}")
        self._robot = robot
        xml = to_mjcf(robot, timestep_s=sample_time_s / substeps, include_frictionloss=coulomb)
        try:
            self.model = mujoco.MjModel.from_xml_string(xml)
        except ValueError as exc:
            raise ConfigError(f"MuJoCo could not compile the robot's model: {exc}") from None
        self.data = mujoco.MjData(self.model)
        self._payload_body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "payload")
        self._step_s = sample_time_s / substeps

    @property
    def robot(self) -> Robot:
        return self._robot

    def reset(self, q0: np.ndarray, qd0: np.ndarray) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = state_vector("q0", q0, self._robot.n_joints)
        self.data.qvel[:] = state_vector("qd0", qd0, self._robot.n_joints)
        mujoco.mj_forward(self.model, self.data)

    def set_payload(self, payload: Payload) -> None:
        """Edit the payload body (mass, principal inertia and its orientation), then recompute the
        model's derived constants so that MuJoCo's dynamics change from this instant on."""
        self._robot = self._robot.with_payload(payload)
        write_payload(self.model, self.data, self._payload_body, payload)

    def steps_in(self, duration_s: float) -> int:
        """The number of MuJoCo steps that make up duration_s."""
        n = int(round(duration_s / self._step_s))
        if abs(n * self._step_s - duration_s) > 1e-12:
            raise ConfigError(f"the MuJoCo plant advances by multiples of {self._step_s} s, got {duration_s}")
        return n

    def advance(self, tau_Nm: np.ndarray, duration_s: float, external_Nm: np.ndarray | None = None) -> None:
        n = self.steps_in(duration_s)
        self.data.ctrl[:] = tau_Nm
        self.data.qfrc_applied[:] = 0.0 if external_Nm is None else external_Nm
        mujoco.mj_step(self.model, self.data, nstep=n)

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        return self.data.qpos.copy(), self.data.qvel.copy()


def write_payload(model: mujoco.MjModel, data: mujoco.MjData, body: int, payload: Payload) -> None:
    """Make `body` of a compiled model the payload (mass, principal inertia and its orientation), then
    recompute the model's derived constants, keeping the state: MuJoCo's dynamics change from this
    instant on (also the FR3 simulator's payload, realtime/franka_sim.py)."""
    inertia = inertia_tensor("payload inertia_kgm2", payload.inertia_kgm2)
    moments, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, axes.ravel())
    model.body_mass[body] = payload.mass_kg
    model.body_inertia[body] = np.maximum(moments, 0.0)
    model.body_iquat[body] = quat
    qpos, qvel = data.qpos.copy(), data.qvel.copy()
    mujoco.mj_setConst(model, data)
    data.qpos[:], data.qvel[:] = qpos, qvel
    mujoco.mj_forward(model, data)
