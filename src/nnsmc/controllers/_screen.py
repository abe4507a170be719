"""The screen in front of every control law (base.Controller.step): a sample with a non-finite input
(q, qd, q_ref, qd_ref or qdd_ref: NaN or +-inf) is rejected.

A rejected sample never reaches the law: nothing is learned and no filter moves, so one bad sample
cannot poison the state. The step returns again the torque of the last accepted sample (zeros before
the first) and counts the rejection. `held` (n + 1,) holds that torque [N m], then the count.

A law with a compiled step applies the screen in a kernel around it (one call from Python instead of
two: every built-in controller; the NNSMC kernel screens inside, so its compiled loops screen too);
Controller.step applies it for every other law.
"""

from __future__ import annotations

import numpy as np

from .._jit import inline_kernel
from ..model.robot import unpacked


@inline_kernel
def finite(q, qd, q_ref, qd_ref, qdd_ref) -> bool:
    """True if every entry of the five (n,) inputs is finite."""
    for j in range(len(q)):
        if not (np.isfinite(q[j]) and np.isfinite(qd[j]) and np.isfinite(q_ref[j]) and np.isfinite(qd_ref[j])
                and np.isfinite(qdd_ref[j])):
            return False
    return True


@inline_kernel
def keep(held, tau) -> None:
    """An accepted sample: its torque tau (n,) is the one to hold."""
    for j in range(len(tau)):
        held[j] = tau[j]


@inline_kernel
def hold(held, tau) -> None:
    """A rejected sample: tau (n,) = the held torque, and one more rejection counted."""
    n = len(tau)
    for j in range(n):
        tau[j] = held[j]
    held[n] += 1.0


@inline_kernel
def screened(law, held, par, packed, like, q, qd, q_ref, qd_ref, qdd_ref):
    """law(par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref) -> tau (n,) behind the screen, the
    nominal model given packed (RobotArrays.packed(): Numba types one array from Python far faster
    than the RobotArrays tuple of fourteen)."""
    if finite(q, qd, q_ref, qd_ref, qdd_ref):
        tau = law(par, unpacked(packed), like, q, qd, q_ref, qd_ref, qdd_ref)
        keep(held, tau)
    else:
        tau = np.empty(len(like))
        hold(held, tau)
    return tau
