"""The compiled step of every built-in controller, one dispatcher for the compiled loops (_loop.py,
_mujoco_loop.py): `controller_step` runs the kernel of the controller's kind, the first item of
`Controller.compiled()`, on its state `mem`, parameters `par` and nominal model, the very kernel the
controller's Python `step` calls.
"""

from __future__ import annotations

from .._jit import kernel
from ._nnsmc_kernel import P_CONFIGURATION, configuration_inertia, nnsmc_step
from .model_based import CONTROLLER_CTC, CONTROLLER_SMC, ctc_step, smc_step
from .neural_adaptive import CONTROLLER_ADAPTIVE, adaptive_step
from .nnsmc import CONTROLLER_NNSMC
from .pd import CONTROLLER_PD, pd_step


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
    else:                                    # CONTROLLER_PD
        tau[:] = pd_step(par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref)
