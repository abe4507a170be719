"""The compiled step of every built-in controller, one dispatcher for the compiled loops (sim/compiled_loop.py,
sim/_mujoco_loop.py): `controller_step` runs the kernel of the controller's kind, the first item of
`Controller.compiled()`, on its state `mem`, parameters `par` and nominal model, the very kernel the
controller's Python `step` calls. `compiled_step` checks a controller's kind before a loop starts.
"""

from __future__ import annotations

from typing import Any

from .._jit import kernel
from ..errors import ConfigError
from ._nnsmc_kernel import P_CONFIGURATION, configuration_inertia, nnsmc_step
from .base import Controller
from .model_based import CONTROLLER_CTC, CONTROLLER_SMC, ctc_step, smc_step
from .neural_adaptive import CONTROLLER_ADAPTIVE, adaptive_step
from .nnsmc import CONTROLLER_NNSMC
from .pd import CONTROLLER_PD, pd_step

KINDS = {CONTROLLER_PD: "pd", CONTROLLER_NNSMC: "nnsmc", CONTROLLER_CTC: "ctc", CONTROLLER_SMC: "smc",
         CONTROLLER_ADAPTIVE: "adaptive"}


def compiled_step(controller: Controller) -> tuple[int, Any, Any, Any] | None:
    """controller.compiled(), refused with a ConfigError when its kind is none of controller_step's."""
    compiled = controller.compiled()
    if compiled is not None and compiled[0] not in KINDS:
        known = ", ".join(f"{k} {name}" for k, name in KINDS.items())
        raise ConfigError(f"controller {controller.name!r}: compiled() gives kind {compiled[0]!r}, which no "
                          f"compiled loop runs (known: {known}); return None from compiled() to run in the Python "
                          "loop")
    return compiled


@kernel
def controller_step(kind, mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau) -> None:
    """Write the torque command (n,) of the controller of this kind into tau and update its mem in
    place; q, qd: the measurement (n,), the reference (n,) each; `like`, a joint tuple, gives n."""
    if kind == CONTROLLER_NNSMC:
        if mem[P_CONFIGURATION] > 0.0:
            configuration_inertia(mem, nominal, like, q)
        nnsmc_step(mem, q, qd, q_ref, qd_ref, qdd_ref, tau)
    elif kind == CONTROLLER_ADAPTIVE:
        adaptive_step(mem, par, q, qd, q_ref, qd_ref, qdd_ref, tau)
    elif kind == CONTROLLER_CTC:
        tau[:] = ctc_step(par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref)
    elif kind == CONTROLLER_SMC:
        tau[:] = smc_step(par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref)
    elif kind == CONTROLLER_PD:
        tau[:] = pd_step(par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref)
    else:                                    # refused before any loop starts (compiled_step)
        raise ValueError("controller_step: unknown compiled controller kind")
