"""The compiled step of the neural-network sliding-mode law (the same equations as nnsmc.py / nn.py,
which stay as the NumPy reference that the tests compare this kernel with).

All state lives in one float64 array `mem` and all parameters in one float64 array `par`, so that
a call from Python unboxes few arguments. Layout of `mem` for B blocks, H hidden neurons, n joints per
block (I = 3 n inputs, O = 2 n outputs):

    [0, W_OUT)                  w_hidden (B, H, I + 1)
    [W_OUT, FILTER)             w_out    (B, O, H + 1)
    FILTER + (0..2)             previous measured velocity
    FILTER + (3..5)             acceleration estimate
    FILTER + 6                  1 once the first sample has been seen
    FILTER + (7..9)             last learning signal D sigma + sigma_dot
"""

from __future__ import annotations

import numpy as np

from .._jit import kernel

# indices into `par`
P_KP, P_KV, P_D, P_ETA = 0, 3, 6, 9
P_MHAT = 12                    # 9 values, row-major
P_XSCALE = 21                  # 3 values: divisors of q, qd, q_ref - q
P_OUT_SCALE, P_ACCEL_GAIN, P_TS, P_LINEAR, P_LEARNING, P_BLOCKS, P_HIDDEN, P_PER_BLOCK = range(24, 32)
N_PAR = 32
FILTER_SIZE = 10


def mem_layout(n_blocks: int, n_hidden: int, per_block: int) -> tuple[int, int, int]:
    """(start of w_out, start of the filter state, total size) of `mem`."""
    w_out = n_blocks * n_hidden * (3 * per_block + 1)
    filt = w_out + n_blocks * 2 * per_block * (n_hidden + 1)
    return w_out, filt, filt + FILTER_SIZE


@kernel
def nnsmc_step(mem, par, q, qd, q_ref, qd_ref, qdd_ref):
    """One control period: acceleration estimate, Eq. (22) sigma, network pass, Eq. (19) law,
    one learning step (Eq. 23-24 / 33-34 and back-propagation). Returns tau (3,), updates mem."""
    n_blocks = int(par[P_BLOCKS])
    n_hidden = int(par[P_HIDDEN])
    n = int(par[P_PER_BLOCK])
    n_in = 3 * n
    n_out = 2 * n
    off_out = n_blocks * n_hidden * (n_in + 1)
    filt = off_out + n_blocks * n_out * (n_hidden + 1)
    ts = par[P_TS]
    gain = par[P_ACCEL_GAIN]
    started = mem[filt + 6] > 0.0
    for j in range(3):
        if started:
            raw = (qd[j] - mem[filt + j]) / ts
            mem[filt + 3 + j] += gain * (raw - mem[filt + 3 + j])
        mem[filt + j] = qd[j]
    mem[filt + 6] = 1.0

    sigma = np.empty(3)
    signal = np.empty(3)
    for j in range(3):
        kp = par[P_KP + j]
        kv = par[P_KV + j]
        sigma[j] = kp * (q[j] - q_ref[j]) + kv * (qd[j] - qd_ref[j])
        sigma_dot = kp * (qd[j] - qd_ref[j]) + kv * (mem[filt + 3 + j] - qdd_ref[j])
        signal[j] = par[P_D + j] * sigma[j] + sigma_dot
        mem[filt + 7 + j] = signal[j]

    linear = par[P_LINEAR] > 0.0
    learning = par[P_LEARNING] > 0.0
    out_scale = par[P_OUT_SCALE]
    n_p = np.empty(3)
    n_v = np.empty(3)
    x = np.empty(n_in + 1)
    o = np.empty(n_hidden + 1)
    g = np.empty(n_out)
    for b in range(n_blocks):
        for k in range(n):
            j = b * n + k
            x[k] = q[j] / par[P_XSCALE]
            x[n + k] = qd[j] / par[P_XSCALE + 1]
            x[2 * n + k] = (q_ref[j] - q[j]) / par[P_XSCALE + 2]
        x[n_in] = 1.0
        base_h = b * n_hidden * (n_in + 1)
        for h in range(n_hidden):
            acc = 0.0
            row = base_h + h * (n_in + 1)
            for i in range(n_in + 1):
                acc += mem[row + i] * x[i]
            o[h] = 0.5 * (1.0 + np.tanh(0.5 * acc))
        o[n_hidden] = 1.0
        base_o = off_out + b * n_out * (n_hidden + 1)
        for i in range(n_out):
            acc = 0.0
            row = base_o + i * (n_hidden + 1)
            for h in range(n_hidden + 1):
                acc += mem[row + h] * o[h]
            if linear:
                out = acc
                slope = 1.0
            else:
                t = np.tanh(acc)
                out = out_scale * t
                slope = out_scale * (1.0 - t * t)
            k = i % n
            j = b * n + k
            if i < n:
                n_p[j] = out
                coeff = par[P_KP + j]
            else:
                n_v[j] = out
                coeff = par[P_KV + j]
            g[i] = par[P_ETA + j] * coeff * signal[j] * slope
        if learning:
            for h in range(n_hidden):
                back = 0.0
                for i in range(n_out):
                    back += g[i] * mem[base_o + i * (n_hidden + 1) + h]
                grad = back * o[h] * (1.0 - o[h])
                row = base_h + h * (n_in + 1)
                for i in range(n_in + 1):
                    mem[row + i] += grad * x[i]
            for i in range(n_out):
                row = base_o + i * (n_hidden + 1)
                for h in range(n_hidden + 1):
                    mem[row + h] += g[i] * o[h]

    v = np.empty(3)
    for j in range(3):
        v[j] = (par[P_KP + j] * (n_p[j] - qd_ref[j]) + par[P_KV + j] * (n_v[j] - qdd_ref[j])
                + par[P_D + j] * sigma[j]) / par[P_KV + j]
    tau = np.empty(3)
    for r in range(3):
        tau[r] = -(par[P_MHAT + 3 * r] * v[0] + par[P_MHAT + 3 * r + 1] * v[1] + par[P_MHAT + 3 * r + 2] * v[2])
    return tau
