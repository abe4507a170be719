"""The four neural-network continuous sliding-mode controllers (Sections 1-1.3), one parameterized law.

Sliding function, Eq. (22) / (32):   sigma = G (x - x_r) = Kp (q - q_ref) + Kv (qd - qd_ref)
Control law, Eq. (19) / (29) / (37) / (39), with G B~ = Kv Mhat^-1 (READING-NOTES 7):

    u = -(G B~)^-1 [G (N - xdot_r) + D sigma] = -Mhat Kv^-1 [Kp (N_p - qd_ref) + Kv (N_v - qdd_ref) + D sigma]

N = [N_p; N_v] is the network's estimate of Z = f + dB u + d (Eq. 12-14). Mhat is
  CNNSMC   the constant nominal inertia matrix M(q_nominal) (n x n) of the controller's own robot model;
  DNNSMC   diag(Jhat_k), Jhat_k = M(q_nominal)_kk: n independent single-axis laws (Eq. 25-34);
  SCNNSMC  the identity (Eq. 36-37);   SDNNSMC  1 per joint (Eq. 38-39).
Beyond the paper, for arms whose inertia varies more than its direct-drive arm's (docs/CONTROLLERS.md):
nominal_inertia "configuration" takes M(q) (its diagonal) of the nominal model at the measured q each
period instead of the constant, and the simplified laws' identity is in units of identity_inertia.
Centralized: one network, inputs (q, qd, q_ref - q) (3n), outputs N (2n). Decentralized: one network per
joint, inputs (q_k, qd_k, q_ref_k - q_k) (3), outputs (N_p_k, N_v_k) (2). For an arm of n joints.
The options, their presets and their resolution for an arm: nnsmc_options.py.

Learning signal, Eq. (14): D sigma + sigma_dot = G (Z - N), with sigma_dot = Kp (qd - qd_ref) +
Kv (qdd_hat - qdd_ref) and qdd_hat estimated from the measured velocity by a filtered difference.
Output k of the position block learns with delta = eta_k Kp_k (d_k sigma_k + sigma_dot_k), of the
velocity block with eta_k Kv_k (d_k sigma_k + sigma_dot_k) (Eq. 23, 33); the hidden layer by
back-propagation of the same signal (nn.py). Eq. (11)'s "D sigma_dot" is read as D sigma (Eq. 9).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ..model.dynamics import mass_matrix
from ..sampling import filtered_difference, lowpass_gain
from . import _nnsmc_kernel as k
from .base import Controller, has_presets, register_controller
from .nn import forward, init_weights, learn

# the options and presets, importable from here as before they had a module of their own
from .nnsmc_options import ARM_PRESETS, GAIN_FIELDS, NNSMCOptions, _hidden, resolve_options
from .nnsmc_options import PAPER_OUTPUT_SCALE as PAPER_OUTPUT_SCALE
from .nnsmc_options import PAPER_READING as PAPER_READING
from .nnsmc_options import PRESETS as PRESETS
from .nnsmc_options import SI_READING as SI_READING

CONTROLLER_NNSMC = 1  # the kind in the compiled loop (sim/compiled_loop.py)


class NNSMCController(Controller):
    """The parameterized law; subclasses fix `centralized` and `simplified` and a registry name.

    `step` runs the compiled kernel (_nnsmc_kernel.py); `reference_step` the same equations in NumPy
    (nn.py), on the same state, as the test oracle. Both screen their inputs (_screen.py) alike.
    State arrays (save_state): w_hidden (B, H, I + 1), w_out (B, O, H + 1) as in nn.py, and the
    acceleration filter (3 n + 1: previous velocity, estimate, started flag, last learning signal).
    """

    centralized: ClassVar[bool]
    simplified: ClassVar[bool]
    Options = NNSMCOptions
    gain_options = GAIN_FIELDS
    screens_inputs = True
    learned = ("w_hidden", "w_out")
    # options that give the arrays their meaning (the estimated Z = f + dB u + d depends on Mhat)
    state_options = ("hidden", "input_scale", "output_scale", "output_activation", "nominal_inertia",
                     "identity_inertia")

    def gains_from(self, options: NNSMCOptions) -> str:
        """The preset named (_preset_values), or the gain rule where "tuned" has no values for this arm
        (with the arm's own adjustments, ARM_PRESETS)."""
        if options.preset != "tuned" or has_presets(self.robot):
            return f"the {options.preset!r} preset"
        adjusted = sorted(ARM_PRESETS.get(self.robot.name, {}).get(self.name, {}))
        return f"the gain rule ({', '.join(adjusted)} of this arm's preset)" if adjusted else "the gain rule"

    def resolve(self, options: NNSMCOptions) -> NNSMCOptions:
        return resolve_options(options, self.name, self.robot, self.sample_time_s, centralized=self.centralized,
                               simplified=self.simplified)

    def __init__(self, robot, options: NNSMCOptions, **kwargs) -> None:
        super().__init__(robot, options, **kwargs)
        o = self.options
        n = robot.n_joints
        self.kp, self.kv, self.d, self.eta = (np.array(getattr(o, name)) for name in GAIN_FIELDS)
        self._configuration = not self.simplified and o.nominal_inertia == "configuration"
        self.nominal = robot.arrays
        self._packed = robot.arrays.packed() if self._configuration else None
        self._entry = None if self._configuration else k.python_entry()
        self._like = (0.0,) * n
        # block b drives joints blocks[b]; centralized: one block of all n joints
        self.blocks = np.arange(n).reshape((1, n) if self.centralized else (n, 1))
        n_blocks, per_block = self.blocks.shape
        self._x_scale = np.repeat(np.array(o.input_scale), per_block)
        self._out_scale = np.repeat(np.array(o.output_scale), per_block)
        *_, w_hidden_at, w_out_at, filter_at, held_at, delayed_at, applied_at, work_at, size = \
            k.mem_layout(n_blocks, o.hidden, per_block)
        self.mem = np.zeros(size)
        self.par = self.mem[:w_hidden_at]     # the header and the per-joint gains
        self._set_parameters(n_blocks, per_block)
        p_mhat = k.mem_layout(n_blocks, o.hidden, per_block)[4]
        # Mhat of the latest period (constant, or rewritten each period with a configuration inertia)
        self.m_hat = self.par[p_mhat:p_mhat + n * n].reshape(n, n)
        # views in nn.py's shapes of the kernel's transposed storage
        self.w_hidden = self.mem[w_hidden_at:w_out_at].reshape(n_blocks, 3 * per_block + 1, o.hidden).transpose(0, 2, 1)
        self.w_out = self.mem[w_out_at:filter_at].reshape(n_blocks, o.hidden + 1, 2 * per_block).transpose(0, 2, 1)
        self._filter = self.mem[filter_at:held_at]
        self._held = self.mem[held_at:delayed_at]
        self._delayed = self.mem[delayed_at:applied_at]    # the torque computed, not yet applied (delay 1)
        # the acceleration of the torque the plant did not apply (set_applied_torque), and its low-pass
        self._unapplied, self._unapplied_lp = self.mem[applied_at:applied_at + n], self.mem[applied_at + n:work_at]
        self.state = self.mem[:held_at]   # parameters, weights and filter; then the screen's and the scratch
        self.reset()

    @classmethod
    def memory_bytes(cls, options: NNSMCOptions, n_joints: int) -> float:
        """The parameters, the weights of the networks (hidden and output layers, biases included),
        the filter and the kernel's scratch, twice (NumPy's views); in Python integers, which cannot
        overflow for any `hidden`."""
        n_blocks, per_block = (1, n_joints) if cls.centralized else (n_joints, 1)
        hidden = _hidden(options, cls.name)
        weights = n_blocks * (hidden * (3 * per_block + 1) + 2 * per_block * (hidden + 1))
        parameters = k.N_PAR + 4 * n_joints + n_joints * n_joints
        scratch = 3 * per_block + 2 * hidden + 2 * per_block + 2 + 4 * n_joints
        return 16.0 * (parameters + weights + k.filter_size(n_joints) + 4 * n_joints + 1 + scratch)

    def _input_matrix(self, q: np.ndarray | None = None) -> np.ndarray:
        """Mhat of the law: nominal M, its diagonal, or mu times the identity (Eq. 18, 28, 36, 38); M
        at the nominal pose, or at q with nominal_inertia = "configuration"."""
        if self.simplified:
            return self.options.identity_inertia * np.eye(self.robot.n_joints)
        m = mass_matrix(self.robot, np.array(self.options.nominal_pose_rad if q is None else q))
        return m if self.centralized else np.diag(np.diag(m))

    def _set_parameters(self, n_blocks: int, per_block: int) -> None:
        o = self.options
        n = self.robot.n_joints
        p_kp, p_kv, p_d, p_eta, p_mhat, *_ = k.mem_layout(n_blocks, o.hidden, per_block)
        par = self.par
        par[p_kp:p_kp + n] = self.kp
        par[p_kv:p_kv + n] = self.kv
        par[p_d:p_d + n] = self.d
        par[p_eta:p_eta + n] = self.eta
        par[p_mhat:p_mhat + n * n] = self._input_matrix().ravel()
        par[k.P_XSCALE:k.P_XSCALE + 3] = o.input_scale
        par[k.P_OUT_SCALE:k.P_OUT_SCALE + 2] = o.output_scale
        par[k.P_ACCEL_GAIN] = lowpass_gain(o.accel_cutoff_hz, self.sample_time_s)
        par[k.P_TS] = self.sample_time_s
        par[k.P_LINEAR] = float(o.output_activation == "linear")
        par[k.P_LEARNING] = float(o.learning)
        par[k.P_LEARN_FIRST] = float(o.learning_order == "learn_first")
        par[k.P_BLOCKS], par[k.P_HIDDEN], par[k.P_PER_BLOCK] = n_blocks, o.hidden, per_block
        par[k.P_CONFIGURATION] = float(self._configuration)
        par[k.P_DELAY] = float(o.compute_delay_samples)

    def _reset(self) -> None:
        rng = np.random.default_rng(self.seed)
        n_blocks, n_hidden, n_in = self.w_hidden.shape
        w_hidden, w_out = init_weights(rng, n_blocks, n_in - 1, n_hidden, self.w_out.shape[1],
                                       self.options.init_range)
        self.w_hidden[...] = w_hidden
        self.w_out[...] = w_out
        self._filter[:] = 0.0
        self._delayed[:] = 0.0
        self._unapplied[:] = 0.0
        self._unapplied_lp[:] = 0.0

    def _state_arrays(self) -> dict[str, np.ndarray]:
        """Weights and filter; with a computation delay also the torque not yet applied, so that a
        loaded state's next step applies what the saver's would have."""
        arrays = {"w_hidden": self.w_hidden, "w_out": self.w_out, "filter": self._filter}
        if self.options.compute_delay_samples:
            arrays["delayed"] = self._delayed
        return arrays

    def network_inputs(self, q, qd, q_ref) -> np.ndarray:
        """(B, 3 n) scaled inputs (q_J, qd_J, (q_ref - q)_J) of each block."""
        b = self.blocks
        x = np.concatenate((q[b], qd[b], (q_ref - q)[b]), axis=1)
        return x / self._x_scale

    def estimate(self, q, qd, q_ref, w_hidden=None, w_out=None):
        """Network pass (NumPy) and N = [N_p (n); N_v (n)] assembled in joint order."""
        p = forward(self.w_hidden if w_hidden is None else w_hidden, self.w_out if w_out is None else w_out,
                    self.network_inputs(q, qd, q_ref), self.options.output_activation == "linear",
                    self._out_scale)
        n_per = self.blocks.shape[1]
        n_p = np.empty(self.robot.n_joints)
        n_v = np.empty(self.robot.n_joints)
        n_p[self.blocks] = p.out[:, :n_per]
        n_v[self.blocks] = p.out[:, n_per:]
        return p, n_p, n_v

    def output_deltas(self, signal: np.ndarray) -> np.ndarray:
        """(B, 2 n) learning signals eta G^T (D sigma + sigma_dot), Eq. (23) / (33)."""
        b = self.blocks
        scaled = self.eta * signal
        return np.concatenate(((self.kp * scaled)[b], (self.kv * scaled)[b]), axis=1)

    def set_period(self, period_s: float) -> None:
        """The acceleration estimate's difference and low-pass use the given period."""
        super().set_period(period_s)
        self.par[k.P_TS] = period_s
        self.par[k.P_ACCEL_GAIN] = lowpass_gain(self.options.accel_cutoff_hz, period_s)

    def set_applied_torque(self, tau_Nm: np.ndarray) -> None:
        """The learning signal's acceleration estimate, at the next step, loses the acceleration that
        the nominal model (Mhat) gives the torque not applied, Mhat^-1 (tau_Nm - the last command),
        low-passed as the estimate is: the network learns Z from the torque the plant applied, not
        from the one it asked for (without this a torque-rate limit or saturation that holds the
        torque back reads as a disturbance to compensate, and the law winds up). A warm start
        (load_state) begins with none."""
        k.tell_applied(self.mem, self._like, np.ascontiguousarray(tau_Nm, dtype=np.float64))

    def _step(self, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
        tau = np.empty(self._shape)
        if self._configuration:
            k.configured_step(self.mem, self._packed, self._like, q, qd, q_ref, qd_ref, qdd_ref, tau)
        else:
            k.nnsmc_step(self.mem, q, qd, q_ref, qd_ref, qdd_ref, tau)
        return tau

    def compiled(self):
        return CONTROLLER_NNSMC, self.mem, self.par, self.nominal

    def reference_step(self, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
        """The same step in NumPy, on the same state (the oracle of the compiled kernel)."""
        return self._screened(self._reference_law, *self._admit(q, qd, q_ref, qd_ref, qdd_ref))

    def _reference_law(self, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
        f = self._filter
        n = self.robot.n_joints
        qd_prev, accel, started, signal = f[0:n], f[n:2 * n], 2 * n, f[2 * n + 1:3 * n + 1]
        if f[started] > 0.0:
            accel[:] = filtered_difference(qd, qd_prev, accel, self.par[k.P_ACCEL_GAIN], self.par[k.P_TS])
            self._unapplied_lp += self.par[k.P_ACCEL_GAIN] * (self._unapplied - self._unapplied_lp)
        self._unapplied[:] = 0.0
        qd_prev[:] = qd
        f[started] = 1.0
        qdd_hat = accel - self._unapplied_lp
        sigma = self.kp * (q - q_ref) + self.kv * (qd - qd_ref)
        sigma_dot = self.kp * (qd - qd_ref) + self.kv * (qdd_hat - qdd_ref)
        p, n_p, n_v = self.estimate(q, qd, q_ref)
        signal[:] = self.d * sigma + sigma_dot
        if self.options.learning:
            learn(self.w_hidden, self.w_out, p, self.output_deltas(signal))
            if self.options.learning_order == "learn_first":
                _, n_p, n_v = self.estimate(q, qd, q_ref)
        v = self.kp * (n_p - qd_ref) + self.kv * (n_v - qdd_ref) + self.d * sigma
        if self._configuration:
            self.m_hat[...] = self._input_matrix(q)
        tau = -self.m_hat @ (v / self.kv)
        if self.options.compute_delay_samples:     # applied one sample late (the kernel's P_DELAY)
            tau, self._delayed[:] = self._delayed.copy(), tau
        return tau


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
