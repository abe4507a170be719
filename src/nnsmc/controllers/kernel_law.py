"""The stateless laws on the nominal model (pd, ctc, smc): each is one kernel of (par, nominal, like,
q, qd, q_ref, qd_ref, qdd_ref), called behind the input screen by `step` (_screen.py) and bare by the
compiled loops (controllers/compiled.py)."""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Callable
from typing import ClassVar

import numpy as np

from .base import Controller


class KernelLaw(Controller):
    """A stateless law that is one kernel: `par` holds the law's parameters (`_parameters()`), then the
    screen's held torque and count (n + 1), which the law's screened kernel `screened_step` finds after
    them; `kind` names the law in the compiled loops."""

    kind: ClassVar[int]
    screened_step: ClassVar[Callable[..., np.ndarray]]
    screens_inputs = True

    def __init__(self, robot, options, **kwargs) -> None:
        super().__init__(robot, options, **kwargs)
        parameters = self._parameters()
        self.par = np.array([*parameters, *np.zeros(robot.n_joints + 1)])
        self._held = self.par[len(parameters):]       # _screen.py's, in the array the kernel already gets
        self.nominal = robot.arrays
        self._packed = robot.arrays.packed()          # the nominal model as the step from Python passes it
        self._like = (0.0,) * robot.n_joints

    @abstractmethod
    def _parameters(self) -> list[float]:
        """The law's parameters as its kernel reads them from par."""

    def _reset(self) -> None:
        """Stateless: nothing to reset."""

    def _step(self, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
        return self.screened_step(self.par, self._packed, self._like, q, qd, q_ref, qd_ref, qdd_ref)

    def compiled(self):
        return self.kind, np.zeros(1), self.par, self.nominal
