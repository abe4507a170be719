"""PD control with gravity compensation from the nominal model: tau = Kp e + Kd e_dot + G_hat(q)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import as_tuple, vector
from ..dynamics import _rnea
from .base import Controller, register_controller

_ZERO3 = np.zeros(3)


@dataclass(frozen=True)
class PDOptions:
    """kp (N m/rad) and kd (N m s/rad) per joint, > 0; gravity_compensation from the nominal model."""

    kp: tuple[float, float, float] = (2500.0, 2500.0, 900.0)
    kd: tuple[float, float, float] = (120.0, 100.0, 30.0)
    gravity_compensation: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", as_tuple(vector("kp", self.kp, 3, positive=True)))
        object.__setattr__(self, "kd", as_tuple(vector("kd", self.kd, 3, positive=True)))


def _pd_torque(kp, kd, q, qd, q_ref, qd_ref, gravity_comp) -> np.ndarray:
    return kp * (q_ref - q) + kd * (qd_ref - qd) + gravity_comp


@register_controller
class PDController(Controller):
    """The first baseline: independent joint PD loops plus the nominal gravity torque."""

    name = "pd"
    Options = PDOptions

    def __init__(self, robot, options, **kwargs) -> None:
        super().__init__(robot, options, **kwargs)
        self._kp = np.array(options.kp)
        self._kd = np.array(options.kd)
        self._nominal = robot.arrays

    def reset(self) -> None:
        """Stateless: nothing to reset."""

    def step(self, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
        g = (_rnea(self._nominal, q, _ZERO3, _ZERO3, self._nominal.gravity)
             if self.options.gravity_compensation else _ZERO3)
        return _pd_torque(self._kp, self._kd, q, qd, q_ref, qd_ref, g)
