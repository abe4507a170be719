"""The four neural-network continuous sliding-mode controllers (Sections 1-1.3), one parameterized law.

Sliding function, Eq. (22) / (32):   sigma = G (x - x_r) = Kp (q - q_ref) + Kv (qd - qd_ref)
Control law, Eq. (19) / (29) / (37) / (39), with G B~ = Kv Mhat^-1 (READING-NOTES 7):

    u = -(G B~)^-1 [G (N - xdot_r) + D sigma] = -Mhat Kv^-1 [Kp (N_p - qd_ref) + Kv (N_v - qdd_ref) + D sigma]

N = [N_p; N_v] is the network's estimate of Z = f + dB u + d (Eq. 12-14). Mhat is
  CNNSMC   the constant nominal inertia matrix M(q_nominal) of the controller's own robot model;
  DNNSMC   diag(Jhat_k), Jhat_k = M(q_nominal)_kk: three independent single-axis laws (Eq. 25-34);
  SCNNSMC  the identity (Eq. 36-37);   SDNNSMC  1 per joint (Eq. 38-39).
Centralized: one network, inputs (q, qd, q_ref - q) (9), outputs N (6). Decentralized: one network per
joint, inputs (q_k, qd_k, q_ref_k - q_k) (3), outputs (N_p_k, N_v_k) (2).

Learning signal, Eq. (14): D sigma + sigma_dot = G (Z - N), with sigma_dot = Kp (qd - qd_ref) +
Kv (qdd_hat - qdd_ref) and qdd_hat estimated from the measured velocity by a filtered difference.
Output k of the position block learns with delta = eta_k Kp_k (d_k sigma_k + sigma_dot_k), of the
velocity block with eta_k Kv_k (d_k sigma_k + sigma_dot_k) (Eq. 23, 33); the hidden layer by
back-propagation of the same signal (nn.py). Eq. (11)'s "D sigma_dot" is read as D sigma (Eq. 9).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np

from .._validation import as_tuple, finite_float, integer, positive_float, vector
from ..dynamics import mass_matrix
from ..errors import ConfigError
from ..estimators import _filtered_difference, lowpass_gain
from ..nn import OUTPUT_ACTIVATIONS, forward, init_weights, learn
from . import _nnsmc_kernel as k
from .base import Controller, register_controller

GAIN_FIELDS = ("kp", "kv", "d", "eta")
CONTROLLER_NNSMC = 1  # the kind in the compiled loop (_loop.py)


@dataclass(frozen=True)
class NNSMCOptions:
    """Options of the four controllers. Gains left as None come from `preset` ("tuned" or "paper").

    kp, kv, d (3,) > 0: G = [Kp Kv] and D of Eq. (20) / (30); eta (3,) > 0: learning rate per joint;
    hidden: hidden neurons per network (CNNSMC 60 in Eq. 23-24, 80 in Section 2.2; DNNSMC 5);
    output_activation "linear" (g' = 1) or "tanh" (bipolar sigmoid, +-output_scale);
    input_scale (3,): divisors of the inputs (q in rad, qd in rad/s, q_ref - q in rad);
    accel_cutoff_hz: low-pass cutoff of the acceleration estimate (None: raw difference);
    nominal_pose_rad (3,): the pose whose M(q) gives the constant Mhat / Jhat_k;
    learning: False freezes the initial random weights; init_range: weights uniform in +-init_range.
    """

    preset: str = "tuned"
    kp: tuple[float, float, float] | None = None
    kv: tuple[float, float, float] | None = None
    d: tuple[float, float, float] | None = None
    eta: tuple[float, float, float] | None = None
    hidden: int | None = None
    output_activation: str = "linear"
    output_scale: float = 1000.0
    input_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    accel_cutoff_hz: float | None = 40.0
    nominal_pose_rad: tuple[float, float, float] = (0.5, 0.5, 0.5)
    learning: bool = True
    init_range: float = 1.0


_PAPER_CENTRALIZED = {"kp": (100.0, 100.0, 100.0), "kv": (60.0, 60.0, 60.0), "d": (20.0, 30.0, 30.0),
                      "eta": (1e-8, 1e-8, 1e-8), "hidden": 60}
_PAPER_DECENTRALIZED = {"kp": (115.0, 150.0, 180.0), "kv": (25.0, 40.0, 20.0), "d": (15.0, 23.0, 20.0),
                        "eta": (4e-7, 6e-6, 6e-6), "hidden": 5}


def _tuned(base: dict[str, Any], d: tuple[float, float, float], eta: tuple[float, float, float]) -> dict:
    return dict(base, d=d, eta=eta)


# "paper": the published gains of Section 2.1; the paper reports none for the simplified controllers,
# which take their full counterpart's. "tuned": Kp, Kv and hidden of the paper, D and eta found by
# `nnsmc tune`, the one procedure of every controller's defaults (docs/TUNING.md), written to the last
# digit: a learning controller's runs can change at rounding level (docs/PERFORMANCE.md).
PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "paper": {"cnnsmc": _PAPER_CENTRALIZED, "scnnsmc": _PAPER_CENTRALIZED,
              "dnnsmc": _PAPER_DECENTRALIZED, "sdnnsmc": _PAPER_DECENTRALIZED},
    "tuned": {
        "cnnsmc": _tuned(_PAPER_CENTRALIZED, (120.0, 92.0, 320.0), (7e-7, 7e-7, 7e-7)),
        "dnnsmc": _tuned(_PAPER_DECENTRALIZED,
                          (21.23466268127137, 184.18613413180037, 453.0061372004559),
                          (9.847154794376248e-06, 2.1759343532803334e-06, 2.7199179416004167e-07)),
        "scnnsmc": _tuned(_PAPER_CENTRALIZED, (80.0, 480.0, 64.0), (1e-6, 1e-6, 1.2e-7)),
        "sdnnsmc": _tuned(_PAPER_DECENTRALIZED,
                          (15.000000000000002, 184.0, 80.0),
                          (1.28e-05, 5.656854249492381e-06, 1.4142135623730952e-07)),
    },
}


def resolve_options(options: NNSMCOptions, controller: str) -> NNSMCOptions:
    """Fill gains left as None from the controller's preset and validate every value."""
    if options.preset not in PRESETS:
        raise ConfigError(f"preset must be one of {sorted(PRESETS)}, got {options.preset!r}")
    base = PRESETS[options.preset][controller]
    values = {f.name: getattr(options, f.name) for f in fields(options)}
    for name in (*GAIN_FIELDS, "hidden"):
        if values[name] is None:
            values[name] = base[name]
    for name in GAIN_FIELDS:
        values[name] = as_tuple(vector(name, values[name], 3, positive=True))
    values["hidden"] = integer("hidden", values["hidden"], low=1)
    if values["output_activation"] not in OUTPUT_ACTIVATIONS:
        raise ConfigError(f"output_activation must be one of {list(OUTPUT_ACTIVATIONS)}, "
                          f"got {values['output_activation']!r}")
    values["output_scale"] = positive_float("output_scale", values["output_scale"])
    values["input_scale"] = as_tuple(vector("input_scale", values["input_scale"], 3, positive=True))
    if values["accel_cutoff_hz"] is not None:
        values["accel_cutoff_hz"] = positive_float("accel_cutoff_hz", values["accel_cutoff_hz"])
    values["nominal_pose_rad"] = as_tuple(vector("nominal_pose_rad", values["nominal_pose_rad"], 3))
    values["init_range"] = finite_float("init_range", values["init_range"], low=0.0)
    if not isinstance(values["learning"], bool):
        raise ConfigError(f"learning must be true or false, got {values['learning']!r}")
    return NNSMCOptions(**values)


class NNSMCController(Controller):
    """The parameterized law; subclasses fix `centralized` and `simplified` and a registry name.

    `step` runs the compiled kernel (_nnsmc_kernel.py); `reference_step` the same equations in NumPy
    (nn.py), on the same state, as the test oracle.
    """

    centralized: ClassVar[bool]
    simplified: ClassVar[bool]
    Options = NNSMCOptions

    def __init__(self, robot, options: NNSMCOptions, **kwargs) -> None:
        super().__init__(robot, resolve_options(options, self.name), **kwargs)
        o = self.options
        self.kp, self.kv, self.d, self.eta = (np.array(getattr(o, n)) for n in GAIN_FIELDS)
        self.m_hat = self._input_matrix()
        # block b drives joints blocks[b]; centralized: one block of all three joints
        self.blocks = np.array([[0, 1, 2]]) if self.centralized else np.array([[0], [1], [2]])
        n_blocks, per_block = self.blocks.shape
        self._x_scale = np.repeat(np.array(o.input_scale), per_block)
        w_out_at, filter_at, work_at, size = k.mem_layout(n_blocks, o.hidden, per_block)
        self.mem = np.zeros(size)
        self.par = self.mem[:k.N_PAR]
        self.par[:] = self._parameters(n_blocks, per_block)
        # views in nn.py's shapes of the kernel's transposed storage
        self.w_hidden = self.mem[k.N_PAR:w_out_at].reshape(n_blocks, 3 * per_block + 1, o.hidden).transpose(0, 2, 1)
        self.w_out = self.mem[w_out_at:filter_at].reshape(n_blocks, o.hidden + 1, 2 * per_block).transpose(0, 2, 1)
        self._filter = self.mem[filter_at:work_at]
        self.state = self.mem[:work_at]   # parameters, weights and filter; the rest is the kernel's scratch
        self.reset()

    def _input_matrix(self) -> np.ndarray:
        """Mhat of the law: nominal M, its diagonal, or the identity (Eq. 18, 28, 36, 38)."""
        if self.simplified:
            return np.eye(3)
        m = mass_matrix(self.robot, np.array(self.options.nominal_pose_rad))
        return m if self.centralized else np.diag(np.diag(m))

    def _parameters(self, n_blocks: int, per_block: int) -> np.ndarray:
        o = self.options
        par = np.zeros(k.N_PAR)
        par[k.P_KP:k.P_KP + 3] = self.kp
        par[k.P_KV:k.P_KV + 3] = self.kv
        par[k.P_D:k.P_D + 3] = self.d
        par[k.P_ETA:k.P_ETA + 3] = self.eta
        par[k.P_MHAT:k.P_MHAT + 9] = self.m_hat.ravel()
        par[k.P_XSCALE:k.P_XSCALE + 3] = o.input_scale
        par[k.P_OUT_SCALE] = o.output_scale
        par[k.P_ACCEL_GAIN] = lowpass_gain(o.accel_cutoff_hz, self.sample_time_s)
        par[k.P_TS] = self.sample_time_s
        par[k.P_LINEAR] = float(o.output_activation == "linear")
        par[k.P_LEARNING] = float(o.learning)
        par[k.P_BLOCKS], par[k.P_HIDDEN], par[k.P_PER_BLOCK] = n_blocks, o.hidden, per_block
        return par

    def reset(self) -> None:
        rng = np.random.default_rng(self.seed)
        n_blocks, n_hidden, n_in = self.w_hidden.shape
        w_hidden, w_out = init_weights(rng, n_blocks, n_in - 1, n_hidden, self.w_out.shape[1],
                                       self.options.init_range)
        self.w_hidden[...] = w_hidden
        self.w_out[...] = w_out
        self._filter[:] = 0.0

    def network_inputs(self, q, qd, q_ref) -> np.ndarray:
        """(B, 3 n) scaled inputs (q_J, qd_J, (q_ref - q)_J) of each block."""
        b = self.blocks
        x = np.concatenate((q[b], qd[b], (q_ref - q)[b]), axis=1)
        return x / self._x_scale

    def estimate(self, q, qd, q_ref, w_hidden=None, w_out=None):
        """Network pass (NumPy) and N = [N_p (3); N_v (3)] assembled in joint order."""
        p = forward(self.w_hidden if w_hidden is None else w_hidden, self.w_out if w_out is None else w_out,
                    self.network_inputs(q, qd, q_ref), self.options.output_activation == "linear",
                    self.options.output_scale)
        n_per = self.blocks.shape[1]
        n_p = np.empty(3)
        n_v = np.empty(3)
        n_p[self.blocks] = p.out[:, :n_per]
        n_v[self.blocks] = p.out[:, n_per:]
        return p, n_p, n_v

    def output_deltas(self, signal: np.ndarray) -> np.ndarray:
        """(B, 2 n) learning signals eta G^T (D sigma + sigma_dot), Eq. (23) / (33)."""
        b = self.blocks
        scaled = self.eta * signal
        return np.concatenate(((self.kp * scaled)[b], (self.kv * scaled)[b]), axis=1)

    def step(self, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
        tau = np.empty(3)
        k.nnsmc_step(self.mem, q, qd, q_ref, qd_ref, qdd_ref, tau)
        return tau

    def compiled(self):
        return CONTROLLER_NNSMC, self.mem, self.par, self.robot.arrays

    def reference_step(self, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
        """The same step in NumPy, on the same state (the oracle of the compiled kernel)."""
        f = self._filter
        if f[6] > 0.0:
            f[3:6] = _filtered_difference(qd, f[0:3], f[3:6], self.par[k.P_ACCEL_GAIN], self.sample_time_s)
        f[0:3] = qd
        f[6] = 1.0
        qdd_hat = f[3:6]
        sigma = self.kp * (q - q_ref) + self.kv * (qd - qd_ref)
        sigma_dot = self.kp * (qd - qd_ref) + self.kv * (qdd_hat - qdd_ref)
        p, n_p, n_v = self.estimate(q, qd, q_ref)
        v = self.kp * (n_p - qd_ref) + self.kv * (n_v - qdd_ref) + self.d * sigma
        u = -self.m_hat @ (v / self.kv)
        f[7:10] = self.d * sigma + sigma_dot
        if self.options.learning:
            learn(self.w_hidden, self.w_out, p, self.output_deltas(f[7:10]))
        return u


@register_controller
class CNNSMC(NNSMCController):
    """Centralized controller with the nominal inertia matrix (Section 1.1)."""

    name = "cnnsmc"
    centralized = True
    simplified = False


@register_controller
class DNNSMC(NNSMCController):
    """Decentralized controller with nominal joint inertias (Section 1.2)."""

    name = "dnnsmc"
    centralized = False
    simplified = False


@register_controller
class SCNNSMC(NNSMCController):
    """Simplified centralized controller: identity instead of Mhat (Section 1.3)."""

    name = "scnnsmc"
    centralized = True
    simplified = True


@register_controller
class SDNNSMC(NNSMCController):
    """Simplified decentralized controller: 1 instead of Jhat_k (Section 1.3)."""

    name = "sdnnsmc"
    centralized = False
    simplified = True
