"""nnsmc's own simulation of the FR3 as `nnsmc drive franka` commands it (docs/FRANKA.md), for the
sim-to-sim comparison with franky-sim: the driver limits the torque's rate of change, and the robot
adds its gravity compensation, computed from its model without the payload at the measured q, to the
command, held over the period; the inner plant (the fr3 with gravity and the scenario's payloads)
clips the sum to the motor limits, as franky-sim does. As the driver does, the plant tells the
controller the torque it applied (Controller.set_applied_torque)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..model.dynamics import gravity_torque
from ..model.robot import Payload, Robot
from ..sim.plant import Plant


class CompensatedPlant(Plant):
    """`inner` driven through the driver's rate limit (torque_rate_Nm_s, None: none) and the robot's
    gravity compensation from `model` (the arm without payload); told(tau) hears each torque applied
    (before the compensation)."""

    name = "fr3-compensated"

    def __init__(self, inner: Plant, model: Robot, torque_rate_Nm_s: float | None,
                 told: Callable[[np.ndarray], None] = lambda tau: None) -> None:
        self.inner, self.model, self.torque_rate_Nm_s, self.told = inner, model, torque_rate_Nm_s, told
        self._last = np.zeros(model.n_joints)

    @property
    def robot(self) -> Robot:
        return self.inner.robot

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        return self.inner.state

    def reset(self, q0: np.ndarray, qd0: np.ndarray) -> None:
        self._last = np.zeros(self.model.n_joints)
        self.inner.reset(q0, qd0)

    def set_payload(self, payload: Payload) -> None:
        self.inner.set_payload(payload)

    def advance(self, tau_Nm: np.ndarray, duration_s: float, external_Nm: np.ndarray | None = None) -> None:
        if self.torque_rate_Nm_s is not None:
            step = self.torque_rate_Nm_s * duration_s
            tau_Nm = np.clip(tau_Nm, self._last - step, self._last + step)
        self._last = np.asarray(tau_Nm, dtype=np.float64).copy()
        self.told(self._last)
        q, _ = self.inner.state
        self.inner.advance(self._last + gravity_torque(self.model, q), duration_s, external_Nm)
