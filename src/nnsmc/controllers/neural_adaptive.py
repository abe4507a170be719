"""A neural adaptive baseline from the literature: the two-layer neural-net robot controller of
F. L. Lewis, A. Yesildirek and K. Liu, "Multilayer neural-net robot controller with guaranteed
tracking performance", IEEE Trans. Neural Networks 7(2), 1996 (also Lewis, Jagannathan and
Yesildirek, Neural Network Control of Robot Manipulators and Nonlinear Systems, 1999, Table 4.3.1).

    e = q_ref - q,  r = e_dot + Lambda e,  x = [1; e; e_dot; q_ref; qd_ref; qdd_ref]
    tau = W^T sigma(V^T x) + Kv r
    W_dot = F sigma r^T - F sigma' V^T x r^T - kappa F ||r|| W
    V_dot = G x (sigma'^T W r)^T - kappa G ||r|| V

integrated with Euler steps at the sampling time. It needs no model of the arm at all; the robust
term of the paper (for bounded weights) is left out, the e-modification (kappa) keeps them bounded.

The law is one kernel, `adaptive_step`, called by the controller's `step` and by the compiled loops
(controllers/compiled.py). Its weights and scratch live in one float64 array `mem`, updated in place,
for n joints, H hidden neurons and I = 5 n + 1 inputs (offsets by `mem_layout`):

    [0, W)        V (I, H), row-major: the hidden weights
    [W, X)        W (H + 1, n), row-major: the output weights, row 0 on the constant 1
    [X, end)      scratch of one step: x (I), V^T x (H), sigma (H + 1), sigma'^T W r (H), r (n)

and its parameters in `par` (indices P_* below, then lam (n) and kv (n), then the input screen's
held torque and count (n + 1), _screen.py).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .._jit import kernel
from .._validation import checked, finite_float, integer, positive_float
from . import gain_rule
from ._screen import finite, hold, keep
from .base import Controller, fill_per_joint, has_presets, register_controller

CONTROLLER_ADAPTIVE = 4  # the kind in the compiled loop (controllers/compiled.py)
P_F, P_G, P_KAPPA, P_TS, P_HIDDEN = range(5)
N_PAR = 5


@kernel
def n_inputs(n_joints: int) -> int:
    """Entries of x: the bias, then e, e_dot, q_ref, qd_ref, qdd_ref (n each)."""
    return 1 + 5 * n_joints


@kernel
def mem_layout(n_joints: int, n_hidden: int):
    """Offsets into `mem` (module docstring): (W, x, V^T x, sigma, sigma'^T W r, r, total size)."""
    n_in = n_inputs(n_joints)
    w = n_in * n_hidden
    x = w + (n_hidden + 1) * n_joints
    vx = x + n_in
    sigma = vx + n_hidden
    back = sigma + n_hidden + 1
    r = back + n_hidden
    return w, x, vx, sigma, back, r, r + n_joints


@kernel
def adaptive_step(mem, par, q, qd, q_ref, qd_ref, qdd_ref, tau) -> None:
    """One control period (module docstring): writes tau (n,), then one Euler step of the tuning laws
    on the weights in mem, every term from the weights before the step."""
    n = q.shape[0]
    n_hidden = int(par[P_HIDDEN])
    n_in = n_inputs(n)
    w_at, x_at, vx_at, sigma_at, back_at, r_at, _ = mem_layout(n, n_hidden)
    v = mem[:w_at].reshape((n_in, n_hidden))
    w = mem[w_at:x_at].reshape((n_hidden + 1, n))
    x = mem[x_at:vx_at]
    vx = mem[vx_at:sigma_at]
    sigma = mem[sigma_at:back_at]
    back = mem[back_at:r_at]
    r = mem[r_at:r_at + n]
    lam = par[N_PAR:N_PAR + n]
    kv = par[N_PAR + n:N_PAR + 2 * n]
    x[0] = 1.0
    for j in range(n):
        e = q_ref[j] - q[j]
        e_dot = qd_ref[j] - qd[j]
        r[j] = e_dot + lam[j] * e
        x[1 + j] = e
        x[1 + n + j] = e_dot
        x[1 + 2 * n + j] = q_ref[j]
        x[1 + 3 * n + j] = qd_ref[j]
        x[1 + 4 * n + j] = qdd_ref[j]
    for h in range(n_hidden):
        vx[h] = 0.0
    for i in range(n_in):                    # V^T x, summed over the inputs in order
        xi = x[i]
        for h in range(n_hidden):
            vx[h] += v[i, h] * xi
    sigma[0] = 1.0                           # the output bias
    for h in range(n_hidden):
        sigma[h + 1] = 1.0 / (1.0 + np.exp(-np.minimum(np.maximum(vx[h], -50.0), 50.0)))
    norm_sq = 0.0
    for j in range(n):
        acc = 0.0
        for h in range(n_hidden + 1):
            acc += w[h, j] * sigma[h]
        tau[j] = acc + kv[j] * r[j]
        norm_sq += r[j] * r[j]
    for h in range(n_hidden):                # sigma'^T W r: d sigma_h / d(V^T x)_h (W r)_h+1
        acc = 0.0
        for j in range(n):
            acc += w[h + 1, j] * r[j]
        back[h] = sigma[h + 1] * (1.0 - sigma[h + 1]) * acc
    ts = par[P_TS]
    decay = par[P_KAPPA] * np.sqrt(norm_sq)  # kappa ||r||
    f = par[P_F]
    for h in range(n_hidden + 1):            # W += Ts F (sigma r^T - sigma' V^T x r^T - kappa ||r|| W)
        slope_vx = 0.0 if h == 0 else sigma[h] * (1.0 - sigma[h]) * vx[h - 1]
        for j in range(n):
            w[h, j] += ts * (f * ((sigma[h] * r[j] - slope_vx * r[j]) - decay * w[h, j]))
    g = par[P_G]
    for i in range(n_in):                    # V += Ts G (x (sigma'^T W r)^T - kappa ||r|| V)
        xi = x[i]
        for h in range(n_hidden):
            v[i, h] += ts * (g * (xi * back[h] - decay * v[i, h]))


@kernel
def _screened_adaptive_step(mem, par, q, qd, q_ref, qd_ref, qdd_ref, tau) -> None:
    """adaptive_step behind the input screen (_screen.py), for the step from Python; the screen's
    held torque and count follow lam and kv in par."""
    held = par[N_PAR + 2 * q.shape[0]:]
    if finite(q, qd, q_ref, qd_ref, qdd_ref):
        adaptive_step(mem, par, q, qd, q_ref, qd_ref, qdd_ref, tau)
        keep(held, tau)
    else:
        hold(held, tau)


@dataclass(frozen=True)
class NeuralAdaptiveOptions:
    """lam (1/s) and kv (N m s/rad) per joint, > 0; hidden neurons; learning rates f (output layer)
    and g (hidden layer), > 0; kappa >= 0 (e-modification); init_range of the hidden weights (the
    output weights start at zero, as in the paper). kv, f, g: `nnsmc tune` (docs/TUNING.md). lam, kv,
    f unset: on a preset arm (base.has_presets) ADAPTIVE_TUNED_3, on any other the rule (gain_rule.py)."""

    lam: tuple[float, ...] | None = None
    kv: tuple[float, ...] | None = None
    hidden: int = 10
    f: float | None = None
    g: float = 0.045000282084089516
    kappa: float = 0.01
    init_range: float = 0.5

    def __post_init__(self) -> None:
        checked(self, "hidden", integer, low=1)
        if self.f is not None:
            checked(self, "f", positive_float)
        checked(self, "g", positive_float)
        checked(self, "kappa", finite_float, low=0.0)
        checked(self, "init_range", finite_float, low=0.0)


ADAPTIVE_TUNED_3 = {"lam": (20.0, 20.0, 20.0), "kv": (134.43642028750978, 430.1965449200313, 95.0609044237429),
                    "f": 3536.2090289033827}


@register_controller
class NeuralAdaptive(Controller):
    """Lewis-Yesildirek-Liu neural-net controller (module docstring)."""

    name = "adaptive"
    Options = NeuralAdaptiveOptions
    gain_options = ("lam", "kv", "f")
    screens_inputs = True
    learned = ("v", "w")           # V (1 + 5 n, hidden), W (hidden + 1, n)
    state_options = ("hidden",)

    def resolve(self, options: NeuralAdaptiveOptions) -> NeuralAdaptiveOptions:
        if options.f is None:
            tuned_f = ADAPTIVE_TUNED_3["f"]
            options = replace(options, f=tuned_f if has_presets(self.robot) else gain_rule.adaptive_rate(tuned_f))
        return fill_per_joint(options, self.robot, ("lam", "kv"), ADAPTIVE_TUNED_3,
                              lambda: gain_rule.adaptive_gains(self.robot, self.sample_time_s))

    def __init__(self, robot, options, **kwargs) -> None:
        super().__init__(robot, options, **kwargs)
        o = self.options
        n = robot.n_joints
        self.par = np.array([o.f, o.g, o.kappa, self.period_s, o.hidden, *o.lam, *o.kv, *np.zeros(n + 1)])
        self._held = self.par[N_PAR + 2 * n:]      # _screen.py's, after lam and kv
        w_at, x_at, *_, size = mem_layout(n, o.hidden)
        self.mem = np.zeros(size)
        self.v = self.mem[:w_at].reshape(n_inputs(n), o.hidden)      # views of the weights in mem
        self.w = self.mem[w_at:x_at].reshape(o.hidden + 1, n)
        self.reset()

    @classmethod
    def memory_bytes(cls, options: NeuralAdaptiveOptions, n_joints: int) -> float:
        """`mem` (the weights and the step's scratch) and `par`."""
        hidden, n_in = options.hidden, n_inputs(n_joints)
        return 8.0 * (n_in * hidden + (hidden + 1) * n_joints + n_in + 3 * hidden + 1 + n_joints
                      + N_PAR + 3 * n_joints + 1)

    def _reset(self) -> None:
        rng = np.random.default_rng(self.seed)
        o = self.options
        self.v[...] = rng.uniform(-o.init_range, o.init_range, size=self.v.shape)
        self.w[...] = 0.0

    def set_period(self, period_s: float) -> None:
        """The Euler steps of the tuning laws take the given period."""
        super().set_period(period_s)
        self.par[P_TS] = period_s

    def _state_arrays(self) -> dict[str, np.ndarray]:
        return {"v": self.v, "w": self.w}

    def _step(self, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
        tau = np.empty(self._shape)
        _screened_adaptive_step(self.mem, self.par, q, qd, q_ref, qd_ref, qdd_ref, tau)
        return tau

    def compiled(self):
        return CONTROLLER_ADAPTIVE, self.mem, self.par, self.robot.arrays
