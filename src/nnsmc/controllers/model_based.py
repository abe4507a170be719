"""Model-based baselines on the controller's nominal model: computed torque and classical sliding
mode with a boundary layer (J.-J. E. Slotine and W. Li, Applied Nonlinear Control, 1991, Ch. 7, 9).

Both use the nominal inverse dynamics ID(q, qd, a) = M(q) a + h(q, qd) + G(q) + F(qd) of their own
robot model (no payload unless the model has one). Each law is one kernel (`ctc_step`, `smc_step`),
called by the controller's `step` and by the compiled loops (controllers/compiled.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._jit import kernel
from .._validation import checked, positive_float
from ..model import vecn as vn
from ..model.dynamics_kernels import arm_model, inverse_dynamics_kernel
from . import gain_rule
from ._screen import screened
from .base import fill_per_joint, register_controller
from .kernel_law import KernelLaw

CONTROLLER_CTC = 2  # the kinds in the compiled loop (controllers/compiled.py)
CONTROLLER_SMC = 3


@kernel
def ctc_step(par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
    """tau = ID_nominal(q, qd, qdd_ref + Kd (qd_ref - qd) + Kp (q_ref - q)); par = (kp (n), kd (n));
    `like`, a joint tuple, gives the number of joints n."""
    n = len(like)
    qdd_cmd = like
    for j in range(n):
        qdd_cmd = vn.put(qdd_cmd, j, qdd_ref[j] + par[n + j] * (qd_ref[j] - qd[j]) + par[j] * (q_ref[j] - q[j]))
    return vn.to_array(inverse_dynamics_kernel(arm_model(nominal, like), vn.of(like, q), vn.of(like, qd), qdd_cmd))


@kernel
def smc_step(par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
    """tau = ID_nominal(q, qd, qdd_r) - Kd s - K sat(s / phi) with s = e_dot + lam e, e = q - q_ref,
    qdd_r = qdd_ref - lam e_dot; par = (lam (n), kd (n), k (n), phi); `like` as in ctc_step."""
    n = len(like)
    s = like
    qdd_r = like
    for j in range(n):
        e_dot = qd[j] - qd_ref[j]
        s = vn.put(s, j, e_dot + par[j] * (q[j] - q_ref[j]))
        qdd_r = vn.put(qdd_r, j, qdd_ref[j] - par[j] * e_dot)
    tau = inverse_dynamics_kernel(arm_model(nominal, like), vn.of(like, q), vn.of(like, qd), qdd_r)
    phi = par[3 * n]
    out = np.empty(n)
    for j in range(n):
        sat = np.minimum(np.maximum(s[j] / phi, -1.0), 1.0)      # np.clip, NaN kept
        out[j] = tau[j] - par[n + j] * s[j] - par[2 * n + j] * sat
    return out


@kernel
def _screened_ctc_step(par, packed, like, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
    """ctc_step behind the input screen (_screen.py), for the step from Python; the screen's held
    torque and count follow the gains in par."""
    return screened(ctc_step, par[2 * len(like):], par, packed, like, q, qd, q_ref, qd_ref, qdd_ref)


@kernel
def _screened_smc_step(par, packed, like, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
    """smc_step behind the input screen, as _screened_ctc_step."""
    return screened(smc_step, par[3 * len(like) + 1:], par, packed, like, q, qd, q_ref, qd_ref, qdd_ref)


@dataclass(frozen=True)
class CTCOptions:
    """Outer-loop gains in acceleration units: kp (1/s^2) and kd (1/s) per joint, > 0. Unset: on a
    preset arm (base.has_presets) CTC_TUNED_3 (`nnsmc tune`, docs/TUNING.md), on any other the rule
    (gain_rule.py)."""

    kp: tuple[float, ...] | None = None
    kd: tuple[float, ...] | None = None


CTC_TUNED_3 = {"kp": (10623.17917165727, 3755.861015019273, 15023.444060077092),
               "kd": (50.19423443411101, 50.19423443411101, 401.5538754728881)}


@register_controller
class ComputedTorque(KernelLaw):
    """tau = ID_nominal(q, qd, qdd_ref + Kd (qd_ref - qd) + Kp (q_ref - q))."""

    name = "ctc"
    Options = CTCOptions
    gain_options = ("kp", "kd")
    kind = CONTROLLER_CTC
    screened_step = staticmethod(_screened_ctc_step)

    def resolve(self, options: CTCOptions) -> CTCOptions:
        return fill_per_joint(options, self.robot, ("kp", "kd"), CTC_TUNED_3,
                              lambda: gain_rule.ctc_gains(self.robot, self.sample_time_s))

    def _parameters(self) -> list[float]:
        return [*self.options.kp, *self.options.kd]


@dataclass(frozen=True)
class SMCOptions:
    """lam (1/s): slope of the sliding surface s = (qd - qd_ref) + lam (q - q_ref); kd (N m s/rad):
    linear gain on s; k (N m): switching gain; phi (rad/s): boundary-layer width of sat(s / phi).
    Unset: on a preset arm (base.has_presets) SMC_TUNED_3 (`nnsmc tune`, docs/TUNING.md), on any other the rule
    (gain_rule.py)."""

    lam: tuple[float, ...] | None = None
    kd: tuple[float, ...] | None = None
    k: tuple[float, ...] | None = None
    phi: float = 0.2

    def __post_init__(self) -> None:
        checked(self, "phi", positive_float)


SMC_TUNED_3 = {"lam": (59.26463943340192, 118.52927886680384, 167.62571371173667),
               "kd": (89.3229250849277, 105.26807673828391, 63.16084604297035),
               "k": (1.12398833678387, 17.98381338854192, 0.2809970841959675)}


@register_controller
class SlidingMode(KernelLaw):
    """Classical sliding mode with a boundary layer:
    tau = ID_nominal(q, qd, qdd_r) - Kd s - K sat(s / phi), with qdd_r = qdd_ref - lam (qd - qd_ref).
    The Coriolis term is evaluated at qd (h(q, qd)) rather than as C(q, qd) qd_r, a common simplification.
    """

    name = "smc"
    Options = SMCOptions
    gain_options = ("lam", "kd", "k")
    kind = CONTROLLER_SMC
    screened_step = staticmethod(_screened_smc_step)

    def resolve(self, options: SMCOptions) -> SMCOptions:
        return fill_per_joint(options, self.robot, ("lam", "kd", "k"), SMC_TUNED_3,
                              lambda: gain_rule.smc_gains(self.robot, self.sample_time_s))

    def _parameters(self) -> list[float]:
        o = self.options
        return [*o.lam, *o.kd, *o.k, o.phi]
