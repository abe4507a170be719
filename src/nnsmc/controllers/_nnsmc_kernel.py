"""The compiled step of the neural-network sliding-mode law (the same equations as nnsmc.py / nn.py,
which stay as the NumPy reference that the tests compare this kernel with).

Parameters and state live in one float64 array `mem` and the torque is written into a given array,
so that a call from Python unboxes few arguments (each has its cost) and boxes nothing; the
kernel allocates nothing. Layout of `mem` for B blocks, H hidden neurons, m joints per block
(n = B m joints, I = 3 m inputs, O = 2 m outputs), its offsets computed by `mem_layout` from the
header's B, H and m:

    [0, N_PAR)                  header: the parameters that are not per joint (indices P_* below)
    KP, KV, D, ETA + (0..n-1)   per-joint gains
    MHAT + (0..n^2-1)           Mhat, row-major (rewritten each period by `configuration_inertia`
                                when the header's P_CONFIGURATION is set)
    [W_HIDDEN, W_OUT)           w_hidden, stored (B, I + 1, H): the transpose of nn.py's (B, H, I + 1)
    [W_OUT, FILTER)             w_out, stored (B, H + 1, O): the transpose of nn.py's (B, O, H + 1)
    FILTER + (0..n-1)           previous measured velocity
    FILTER + (n..2n-1)          acceleration estimate
    FILTER + 2n                 1 once the first sample has been seen
    FILTER + (2n+1..3n)         last learning signal D sigma + sigma_dot
    HELD + (0..n)               the screen's last torque and rejected-sample count (_screen.py)
    DELAYED + (0..n-1)          with a computation delay (P_DELAY): the torque computed at the last
                                accepted sample, applied at the next one (zeros before the first)
    APPLIED + (0..n-1)          the acceleration the nominal model gives the torque the plant did not
                                apply of the last command, Mhat^-1 (tau_applied - tau), as told by
                                set_applied_torque (zeros: applied as commanded); the next step
                                consumes it
    APPLIED + (n..2n-1)         its low-pass, by the acceleration estimate's gain: subtracted from the
                                estimate in the learning signal (the network learns from the torque
                                applied, not from the one it asked for)
    [WORK, end)                 scratch of one step (inputs, hidden outputs, output signals, ...)

The transposed storage lets the sums over inputs run across neurons (vectorized) while each sum
still adds its terms in the order of nn.py's definition.
"""

from __future__ import annotations

import numpy as np

from .._jit import inline_kernel, kernel
from ..model import vecn as vn
from ..model.dynamics_kernels import arm_model, link_frames, mass_frames, solve_spd
from ..model.robot import unpacked
from ._screen import finite, hold, keep

# indices into the header, mem[:N_PAR]
P_XSCALE = 0                   # 3 values: divisors of q, qd, q_ref - q
P_OUT_SCALE = 3                # 2 values: scale of the position block N_p, of the velocity block N_v
(P_ACCEL_GAIN, P_TS, P_LINEAR, P_LEARNING, P_LEARN_FIRST, P_BLOCKS, P_HIDDEN,
 P_PER_BLOCK, P_CONFIGURATION, P_DELAY) = range(5, 15)
N_PAR = 15


def filter_size(n_joints: int) -> int:
    """Entries of the filter state: previous velocity, acceleration estimate, started flag, signal."""
    return 3 * n_joints + 1


@kernel
def mem_layout(n_blocks: int, n_hidden: int, per_block: int):
    """Offsets into `mem` (module docstring): (kp, kv, d, eta, mhat, w_hidden, w_out, filter, held,
    delayed, applied, work, total size)."""
    n = n_blocks * per_block
    n_in = 3 * per_block
    n_out = 2 * per_block
    kp = N_PAR
    mhat = kp + 4 * n
    w_hidden = mhat + n * n
    w_out = w_hidden + n_blocks * n_hidden * (n_in + 1)
    filt = w_out + n_blocks * n_out * (n_hidden + 1)
    held = filt + 3 * n + 1
    delayed = held + n + 1
    applied = delayed + n
    work = applied + 2 * n
    size = work + (n_in + 1) + (n_hidden + 1) + n_out + n_hidden + 4 * n
    return kp, kp + n, kp + 2 * n, kp + 3 * n, mhat, w_hidden, w_out, filt, held, delayed, applied, work, size


@kernel
def configuration_inertia(mem, nominal, like, q) -> None:
    """Mhat = M(q) of the nominal model at the measured q (its diagonal for a decentralized law),
    written into mem for the step that follows; a non-finite q leaves Mhat as it was (the step holds
    its torque). `like`, a joint tuple, gives n."""
    for j in range(len(like)):
        if not np.isfinite(q[j]):
            return
    par = mem[:N_PAR]
    n = len(like)
    p_mhat = mem_layout(int(par[P_BLOCKS]), int(par[P_HIDDEN]), int(par[P_PER_BLOCK]))[4]
    qt = vn.of(like, q)
    arm = arm_model(nominal, like)
    m = mass_frames(arm, link_frames(arm, qt), qt)
    centralized = int(par[P_PER_BLOCK]) == n
    for r in range(n):
        for c in range(n):
            mem[p_mhat + n * r + c] = m[n * r + c] if centralized or r == c else 0.0


@inline_kernel
def _hidden_and_net(w_hidden, w_out, b, x, o, g, n_in, n_hidden, n_out):
    """Network pass of block b: o (H + 1) hidden outputs with the constant 1, g (O) the output nets."""
    # hidden layer, summed over the inputs in order (vectorized across neurons)
    for h in range(n_hidden):
        o[h] = 0.0
    for i in range(n_in + 1):
        xi = x[i]
        for h in range(n_hidden):
            o[h] += w_hidden[b, i, h] * xi
    for h in range(n_hidden):
        o[h] = 1.0 / (1.0 + np.exp(-o[h]))
    o[n_hidden] = 1.0
    for i in range(n_out):
        g[i] = 0.0
    for h in range(n_hidden + 1):
        oh = o[h]
        for i in range(n_out):
            g[i] += w_out[b, h, i] * oh


@inline_kernel
def _output(scale, net, linear):
    """(N_i, dN_i/dnet_i) of an output with net input `net` in a block of scale s: N_i = s g(net)."""
    if linear:
        return scale * net, scale
    t = np.tanh(net)
    return scale * t, scale * (1.0 - t * t)


@kernel
def nnsmc_step(mem, q, qd, q_ref, qd_ref, qdd_ref, tau):
    """One control period: acceleration estimate, Eq. (22) sigma, network pass, Eq. (19) law,
    one learning step (Eq. 23-24 / 33-34 and back-propagation), before or after the law's network
    pass (P_LEARN_FIRST). Writes tau (n,), updates mem; with P_DELAY set, tau is the torque computed
    at the previous accepted sample (zeros at the first) and this sample's is kept for the next (one
    sample of computation delay). A sample with a non-finite input changes nothing but the count: tau
    is the held torque (_screen.py), the torque applied at the last accepted sample."""
    par = mem[:N_PAR]
    n_blocks = int(par[P_BLOCKS])
    n_hidden = int(par[P_HIDDEN])
    m = int(par[P_PER_BLOCK])
    n_joints = n_blocks * m
    n_in = 3 * m
    n_out = 2 * m
    p_kp, p_kv, p_d, p_eta, p_mhat, w_hidden_at, w_out_at, filt, held_at, delayed_at, applied_at, work, _ = \
        mem_layout(n_blocks, n_hidden, m)
    held = mem[held_at:delayed_at]
    if not finite(q, qd, q_ref, qd_ref, qdd_ref):
        hold(held, tau)
        return
    qd_prev = mem[filt:filt + n_joints]
    accel = mem[filt + n_joints:filt + 2 * n_joints]
    started_at = filt + 2 * n_joints
    signal = mem[started_at + 1:started_at + 1 + n_joints]
    x = mem[work:work + n_in + 1]
    o = mem[work + n_in + 1:work + n_in + n_hidden + 2]
    g = mem[work + n_in + n_hidden + 2:work + n_in + n_hidden + n_out + 2]
    grad = mem[work + n_in + n_hidden + n_out + 2:work + n_in + 2 * n_hidden + n_out + 2]
    vec = work + n_in + 2 * n_hidden + n_out + 2
    sigma = mem[vec:vec + n_joints]
    n_p = mem[vec + n_joints:vec + 2 * n_joints]
    n_v = mem[vec + 2 * n_joints:vec + 3 * n_joints]
    v = mem[vec + 3 * n_joints:vec + 4 * n_joints]

    ts = par[P_TS]
    gain = par[P_ACCEL_GAIN]
    started = mem[started_at] > 0.0
    unapplied = mem[applied_at:applied_at + n_joints]
    unapplied_lp = mem[applied_at + n_joints:applied_at + 2 * n_joints]
    for j in range(n_joints):
        if started:
            accel[j] += gain * ((qd[j] - qd_prev[j]) / ts - accel[j])
            unapplied_lp[j] += gain * (unapplied[j] - unapplied_lp[j])
        unapplied[j] = 0.0
        qd_prev[j] = qd[j]
    mem[started_at] = 1.0
    for j in range(n_joints):
        kp = mem[p_kp + j]
        kv = mem[p_kv + j]
        sigma[j] = kp * (q[j] - q_ref[j]) + kv * (qd[j] - qd_ref[j])
        sigma_dot = kp * (qd[j] - qd_ref[j]) + kv * (accel[j] - unapplied_lp[j] - qdd_ref[j])
        signal[j] = mem[p_d + j] * sigma[j] + sigma_dot

    linear = par[P_LINEAR] > 0.0
    learning = par[P_LEARNING] > 0.0
    learn_first = learning and par[P_LEARN_FIRST] > 0.0
    scale_p, scale_v = par[P_OUT_SCALE], par[P_OUT_SCALE + 1]   # position block, velocity block
    w_hidden = mem[w_hidden_at:w_out_at].reshape((n_blocks, n_in + 1, n_hidden))
    w_out = mem[w_out_at:filt].reshape((n_blocks, n_hidden + 1, n_out))
    for b in range(n_blocks):
        for k in range(m):
            j = b * m + k
            x[k] = q[j] / par[P_XSCALE]
            x[m + k] = qd[j] / par[P_XSCALE + 1]
            x[2 * m + k] = (q_ref[j] - q[j]) / par[P_XSCALE + 2]
        x[n_in] = 1.0
        _hidden_and_net(w_hidden, w_out, b, x, o, g, n_in, n_hidden, n_out)
        for i in range(n_out):
            j = b * m + i % m
            if i < m:
                out, slope = _output(scale_p, g[i], linear)
                n_p[j] = out
                coeff = mem[p_kp + j]
            else:
                out, slope = _output(scale_v, g[i], linear)
                n_v[j] = out
                coeff = mem[p_kv + j]
            g[i] = mem[p_eta + j] * coeff * signal[j] * slope
        if learning:
            for h in range(n_hidden):      # back-propagation through the pre-update output weights
                back = 0.0
                for i in range(n_out):
                    back += g[i] * w_out[b, h, i]
                grad[h] = back * o[h] * (1.0 - o[h])
            for i in range(n_in + 1):
                xi = x[i]
                for h in range(n_hidden):
                    w_hidden[b, i, h] += grad[h] * xi
            for h in range(n_hidden + 1):
                oh = o[h]
                for i in range(n_out):
                    w_out[b, h, i] += g[i] * oh
        if learn_first:                    # the law uses the weights this sample has just learned
            _hidden_and_net(w_hidden, w_out, b, x, o, g, n_in, n_hidden, n_out)
            for i in range(m):
                n_p[b * m + i], _ = _output(scale_p, g[i], linear)
                n_v[b * m + i], _ = _output(scale_v, g[m + i], linear)

    for j in range(n_joints):
        v[j] = (mem[p_kp + j] * (n_p[j] - qd_ref[j]) + mem[p_kv + j] * (n_v[j] - qdd_ref[j])
                + mem[p_d + j] * sigma[j]) / mem[p_kv + j]
    for r in range(n_joints):             # tau = -Mhat v, each row summed in column order
        row = p_mhat + n_joints * r
        acc = mem[row] * v[0]
        for c in range(1, n_joints):
            acc += mem[row + c] * v[c]
        tau[r] = -acc
    if par[P_DELAY] > 0.0:                # one sample late: apply the previous sample's torque, keep this one
        for j in range(n_joints):
            fresh = tau[j]
            tau[j] = mem[delayed_at + j]
            mem[delayed_at + j] = fresh
    keep(held, tau)


@kernel
def tell_applied(mem, like, tau_applied) -> None:
    """APPLIED (module docstring) = Mhat^-1 (tau_applied - the held torque, the last command), by the
    dynamics' Cholesky solve (solve_spd: Mhat is symmetric positive definite); for
    Controller.set_applied_torque. `like`, a joint tuple, gives n."""
    par = mem[:N_PAR]
    n = len(like)
    _, _, _, _, p_mhat, _, _, _, held_at, _, applied_at, _, _ = \
        mem_layout(int(par[P_BLOCKS]), int(par[P_HIDDEN]), int(par[P_PER_BLOCK]))
    shortfall = vn.sub(vn.of(like, tau_applied), vn.of(like, mem[held_at:held_at + n]))
    x = solve_spd(vn.of(vn.squared(like), mem[p_mhat:p_mhat + n * n]), shortfall)
    for j in range(n):
        mem[applied_at + j] = x[j]


@kernel
def configured_step(mem, packed, like, q, qd, q_ref, qd_ref, qdd_ref, tau) -> None:
    """configuration_inertia, then nnsmc_step, in one call from Python; the nominal model comes as
    RobotArrays.packed() (Numba types one array far faster than the RobotArrays tuple of fourteen)."""
    configuration_inertia(mem, unpacked(packed), like, q)
    nnsmc_step(mem, q, qd, q_ref, qd_ref, qdd_ref, tau)


@kernel
def checked_step(mem, q, qd, q_ref, qd_ref, qdd_ref, tau) -> bool:
    """nnsmc_step called from Python, if all five inputs have the length of tau (n joints); False,
    and nothing done, otherwise. Compiled for float64 C-contiguous arrays alone (python_entry)."""
    n = tau.shape[0]
    if q.shape[0] != n or qd.shape[0] != n or q_ref.shape[0] != n or qd_ref.shape[0] != n or qdd_ref.shape[0] != n:
        return False
    nnsmc_step(mem, q, qd, q_ref, qd_ref, qdd_ref, tau)
    return True


_ENTRY_SIGNATURE = "boolean(" + ", ".join(["float64[::1]"] * 7) + ")"


def python_entry():
    """checked_step for float64 C-contiguous arrays, loaded from the kernel cache or compiled once,
    and closed to every other type: another input is a TypeError at once, not a new compilation."""
    if not checked_step.signatures:
        checked_step.compile(_ENTRY_SIGNATURE)
        checked_step.disable_compile()
    return checked_step
