"""The compiled step of every built-in controller, one dispatcher for the compiled loops (sim/compiled_loop.py,
sim/_mujoco_loop.py): `controller_step` runs the kernel of the controller's kind, the first item of
`Controller.compiled()`, on its state `mem`, parameters `par` and nominal model, the very kernel the
controller's Python `step` calls. `compiled_step` checks a controller's kind before a loop starts.
"""

from __future__ import annotations

from typing import Any

from numba import types
from numba.extending import overload

from .._jit import kernel
from ..errors import ConfigError
from ._nnsmc_kernel import P_CONFIGURATION, configuration_inertia, nnsmc_step
from .base import Controller
from .model_based import CONTROLLER_CTC, CONTROLLER_SMC, ctc_step, smc_step
from .neural_adaptive import CONTROLLER_ADAPTIVE, adaptive_step
from .nnsmc import CONTROLLER_NNSMC
from .pd import CONTROLLER_PD, pd_step


def compiled_step(controller: Controller) -> tuple[int, Any, Any, Any] | None:
    """controller.compiled(), refused with a ConfigError when its kind is none of controller_step's."""
    compiled = controller.compiled()
    if compiled is not None and compiled[0] not in LAWS:
        known = ", ".join(f"{k} {law.py_func.__name__.removesuffix('_law')}" for k, law in LAWS.items())
        raise ConfigError(f"controller {controller.name!r}: compiled() gives kind {compiled[0]!r}, which no "
                          f"compiled loop runs (known: {known}); return None from compiled() to run in the Python "
                          "loop")
    return compiled


@kernel
def nnsmc_law(mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau) -> None:
    """The four NNSMC controllers' step (Mhat at q first with nominal_inertia "configuration")."""
    if mem[P_CONFIGURATION] > 0.0:
        configuration_inertia(mem, nominal, like, q)
    nnsmc_step(mem, q, qd, q_ref, qd_ref, qdd_ref, tau)


@kernel
def adaptive_law(mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau) -> None:
    adaptive_step(mem, par, q, qd, q_ref, qd_ref, qdd_ref, tau)


@kernel
def ctc_law(mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau) -> None:
    tau[:] = ctc_step(par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref)


@kernel
def smc_law(mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau) -> None:
    tau[:] = smc_step(par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref)


@kernel
def pd_law(mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau) -> None:
    tau[:] = pd_step(par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref)


LAWS = {CONTROLLER_PD: pd_law, CONTROLLER_NNSMC: nnsmc_law, CONTROLLER_CTC: ctc_law, CONTROLLER_SMC: smc_law,
        CONTROLLER_ADAPTIVE: adaptive_law}      # the kinds controller_step runs, and each one's law


@kernel
def any_law(kind, mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau) -> None:
    """The law of the kind given at run time: every law is compiled in."""
    if kind == CONTROLLER_NNSMC:
        nnsmc_law(mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau)
    elif kind == CONTROLLER_ADAPTIVE:
        adaptive_law(mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau)
    elif kind == CONTROLLER_CTC:
        ctc_law(mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau)
    elif kind == CONTROLLER_SMC:
        smc_law(mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau)
    elif kind == CONTROLLER_PD:
        pd_law(mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau)
    else:                                    # refused before any loop starts (compiled_step)
        raise ValueError("controller_step: unknown compiled controller kind")


def controller_step(kind, mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau) -> None:
    """Write the torque command (n,) of the controller of this kind into tau and update its mem in
    place; q, qd: the measurement (n,), the reference (n,) each; `like`, a joint tuple, gives n.

    Called from kernels only. A kernel compiled with `kind` typed as its value (_jit.entry's
    `literal`) compiles that kind's law alone (a first run compiles less); typed as an integer, every
    law (any_law)."""
    raise TypeError("controller_step runs inside compiled kernels only")


@overload(controller_step, prefer_literal=True, jit_options={"cache": True, "nogil": True})
def _controller_step(kind, mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau):
    if isinstance(kind, types.IntegerLiteral):
        law = LAWS.get(kind.literal_value)
        if law is None:
            raise ConfigError(f"controller_step: unknown compiled controller kind {kind.literal_value}")
        return lambda kind, mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau: \
            law(mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau)
    return lambda kind, mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau: \
        any_law(kind, mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau)
