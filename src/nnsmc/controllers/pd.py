"""PD control with gravity compensation from the nominal model: tau = Kp e + Kd e_dot + G_hat(q)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._jit import kernel
from ..model import vecn as vn
from ..model.dynamics_kernels import rnea
from . import gain_rule
from ._screen import screened
from .base import fill_per_joint, register_controller
from .kernel_law import KernelLaw

CONTROLLER_PD = 0  # the kind in the compiled loop (sim/compiled_loop.py)


@dataclass(frozen=True)
class PDOptions:
    """kp (N m/rad) and kd (N m s/rad) per joint, > 0; gravity_compensation from the nominal model.
    Unset: on a preset arm (base.has_presets) TUNED_3 (`nnsmc tune`, docs/TUNING.md, from the design
    rule kp = (2500, 2500, 900), kd = (120, 100, 30)), on any other the default-gain rule (gain_rule.py)."""

    kp: tuple[float, ...] | None = None
    kd: tuple[float, ...] | None = None
    gravity_compensation: bool = True


TUNED_3 = {"kp": (20160.566759358226, 57022.6938724252, 10264.084897036535),
           "kd": (21.31231158775744, 200.9344006195189, 85.24924635102974)}


@kernel
def pd_step(par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
    """tau = Kp (q_ref - q) + Kd (qd_ref - qd) + G_hat(q); par = (kp (n), kd (n), gravity on/off,
    then the screen's held torque and count (n + 1)); `like`, a joint tuple, gives the kernels the
    number of joints n; qdd_ref is not used (the signature of every kernel law, kernel_law.py)."""
    n = len(like)
    tau = par[0:n] * (q_ref - q) + par[n:2 * n] * (qd_ref - qd)
    if par[2 * n] > 0.0:
        zero = vn.zeros_like(like)
        tau = tau + rnea(nominal, vn.of(like, q), zero, zero, nominal.gravity)
    return tau


@kernel
def _screened_pd_step(par, packed, like, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
    """pd_step behind the input screen (_screen.py), for the step from Python."""
    return screened(pd_step, par[2 * len(like) + 1:], par, packed, like, q, qd, q_ref, qd_ref, qdd_ref)


@register_controller
class PDController(KernelLaw):
    """The first baseline: independent joint PD loops plus the nominal gravity torque."""

    name = "pd"
    Options = PDOptions
    gain_options = ("kp", "kd")
    kind = CONTROLLER_PD
    screened_step = staticmethod(_screened_pd_step)

    def resolve(self, options: PDOptions) -> PDOptions:
        return fill_per_joint(options, self.robot, ("kp", "kd"), TUNED_3,
                              lambda: gain_rule.pd_gains(self.robot, self.sample_time_s))

    def _parameters(self) -> list[float]:
        o = self.options
        return [*o.kp, *o.kd, float(o.gravity_compensation)]
