"""The plant interface and the analytic plant (this package's own dynamics, integrated by RK4).

A plant holds the true state and true parameters; the loop only asks it to advance under a held
torque, to change its payload, and to report its true state for recording and sensing.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np

from .._jit import kernel
from .._validation import integer, state_vector
from ..model import vecn as vn
from ..model.dynamics_kernels import arm_model
from ..model.robot import Payload, Robot, unpacked
from .integrators import _integrate


class Plant(ABC):
    """A simulated arm the loop can drive.

    A plant class declares its registry `name`, the `options` its experiment table may set ({key:
    type}, build's keywords) and the compiled `engine` of simulation.py that can step it ("compiled",
    "mujoco"; None: the Python loop). The engine is the class's own word, never inherited: a subclass
    that changes how the arm advances runs in the Python loop unless it declares an engine again.
    """

    name: ClassVar[str]
    options: ClassVar[dict[str, type]] = {}
    engine: ClassVar[str | None] = None

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "engine" not in cls.__dict__:
            cls.engine = None

    @classmethod
    def build(cls, robot: Robot, sample_time_s: float, **options: Any) -> Plant:
        """The plant on the true arm `robot` for a loop sampled every sample_time_s, with `options`."""
        return cls(robot, **options)

    @property
    @abstractmethod
    def robot(self) -> Robot:
        """The plant's true robot, current payload included."""

    @abstractmethod
    def reset(self, q0: np.ndarray, qd0: np.ndarray) -> None:
        """Put the arm at rest state (q0, qd0)."""

    @abstractmethod
    def set_payload(self, payload: Payload) -> None:
        """Change the tip payload now (the dynamics change from this instant on)."""

    @abstractmethod
    def advance(self, tau_Nm: np.ndarray, duration_s: float, external_Nm: np.ndarray | None = None) -> None:
        """Integrate the true dynamics for duration_s under the constant motor torque tau_Nm (n,)
        (already within the motor limits) plus an external joint torque external_Nm (n,)."""

    @property
    @abstractmethod
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """True (q, qd), rad and rad/s, copies."""


@kernel
def advance_state(model, x, like, tau, external, duration: float, substeps: int) -> None:
    """x = (q, qd) (2 n,) of the arm `model` (RobotArrays.packed()) advanced in place by `duration` s
    under the constant torque tau + external (n,) each, `substeps` RK4 steps; `like`, a joint tuple,
    gives n."""
    n = len(like)
    torque = like
    for j in range(n):
        torque = vn.put(torque, j, tau[j] + external[j])
    q, qd = _integrate(arm_model(unpacked(model), like), vn.of(like, x[:n]), vn.of(like, x[n:]), torque, duration,
                       substeps)
    for j in range(n):
        x[j] = q[j]
        x[n + j] = qd[j]


class AnalyticPlant(Plant):
    """The arm of model/robot.py / model/dynamics_kernels.py (Eq. (1)), integrated by RK4.

    For the kernels that advance it in place (advance_state): `x`, the true state (q, qd) (2 n,);
    `model`, the arm with its current payload packed (RobotArrays.packed()); `like`, a joint tuple.

    Parameters
    ----------
    robot : Robot
        The true arm, its payload included (the plant's parameters, not the controller's model).
    substeps : int, default 2
        RK4 steps per advance (per control sample in the loop), >= 1.

    Raises
    ------
    ConfigError
        If substeps is not an integer >= 1.
    """

    name = "analytic"
    options = {"substeps": int}
    engine = "compiled"

    def __init__(self, robot: Robot, *, substeps: int = 2) -> None:
        self.substeps = integer("substeps", substeps, low=1)
        self.like = (0.0,) * robot.n_joints
        self.x = np.zeros(2 * robot.n_joints)
        self._no_external = np.zeros(robot.n_joints)
        self._arms: dict[Payload, tuple[Robot, np.ndarray]] = {}    # by payload: episodes come back to them
        self._robot, self.model = robot, robot.arrays.packed()
        self._arms[robot.payload] = (self._robot, self.model)

    @property
    def robot(self) -> Robot:
        return self._robot

    def reset(self, q0: np.ndarray, qd0: np.ndarray) -> None:
        n = self._robot.n_joints
        self.x[:n] = state_vector("q0", q0, n)
        self.x[n:] = state_vector("qd0", qd0, n)

    def set_payload(self, payload: Payload) -> None:
        if payload not in self._arms:
            robot = self._robot.with_payload(payload)
            self._arms[payload] = (robot, robot.arrays.packed())
        self._robot, self.model = self._arms[payload]

    def advance(self, tau_Nm: np.ndarray, duration_s: float, external_Nm: np.ndarray | None = None) -> None:
        external = self._no_external if external_Nm is None else np.asarray(external_Nm, dtype=np.float64)
        advance_state(self.model, self.x, self.like, np.asarray(tau_Nm, dtype=np.float64), external, duration_s,
                      self.substeps)

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        n = self._robot.n_joints
        return self.x[:n].copy(), self.x[n:].copy()
