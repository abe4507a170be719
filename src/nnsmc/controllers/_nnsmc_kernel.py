"""The compiled step of the neural-network sliding-mode law (the same equations as nnsmc.py / nn.py,
which stay as the NumPy reference that the tests compare this kernel with).

Parameters and state live in one float64 array `mem` and the torque is written into a given array,
so that a call from Python unboxes few arguments (each costs about 0.1 us) and boxes nothing; the
kernel allocates nothing. Layout of `mem` for B blocks, H hidden neurons, n joints per block
(I = 3 n inputs, O = 2 n outputs):

    [0, N_PAR)                  parameters (indices P_* below), constant
    [N_PAR, W_OUT)              w_hidden, stored (B, I + 1, H): the transpose of nn.py's (B, H, I + 1)
    [W_OUT, FILTER)             w_out, stored (B, H + 1, O): the transpose of nn.py's (B, O, H + 1)
    FILTER + (0..2)             previous measured velocity
    FILTER + (3..5)             acceleration estimate
    FILTER + 6                  1 once the first sample has been seen
    FILTER + (7..9)             last learning signal D sigma + sigma_dot
    [WORK, end)                 scratch of one step (inputs, hidden outputs, output signals, ...)

The transposed storage lets the sums over inputs run across neurons (vectorized) while each sum
still adds its terms in the order of nn.py's definition.
"""

from __future__ import annotations

import numpy as np

from .._jit import inline_kernel, kernel

# indices into the parameters, mem[:N_PAR]
P_KP, P_KV, P_D, P_ETA = 0, 3, 6, 9
P_MHAT = 12                    # 9 values, row-major
P_XSCALE = 21                  # 3 values: divisors of q, qd, q_ref - q
P_OUT_SCALE = 24               # 2 values: scale of the position block N_p, of the velocity block N_v
(P_ACCEL_GAIN, P_TS, P_LINEAR, P_LEARNING, P_LEARN_FIRST, P_BLOCKS, P_HIDDEN,
 P_PER_BLOCK) = range(26, 34)
N_PAR = 34
FILTER_SIZE = 10


@kernel
def mem_layout(n_blocks: int, n_hidden: int, per_block: int) -> tuple[int, int, int, int]:
    """(start of w_out, start of the filter state, start of the scratch space, total size) of `mem`;
    w_hidden starts at N_PAR."""
    n_in = 3 * per_block
    n_out = 2 * per_block
    w_out = N_PAR + n_blocks * n_hidden * (n_in + 1)
    filt = w_out + n_blocks * n_out * (n_hidden + 1)
    work = filt + FILTER_SIZE
    return w_out, filt, work, work + (n_in + 1) + (n_hidden + 1) + n_out + n_hidden + 12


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
    pass (P_LEARN_FIRST). Writes tau (3,), updates mem."""
    par = mem[:N_PAR]
    n_blocks = int(par[P_BLOCKS])
    n_hidden = int(par[P_HIDDEN])
    n = int(par[P_PER_BLOCK])
    n_in = 3 * n
    n_out = 2 * n
    w_out_at, filt, work, _ = mem_layout(n_blocks, n_hidden, n)
    qd_prev = mem[filt:filt + 3]
    accel = mem[filt + 3:filt + 6]
    signal = mem[filt + 7:filt + 10]
    x = mem[work:work + n_in + 1]
    o = mem[work + n_in + 1:work + n_in + n_hidden + 2]
    g = mem[work + n_in + n_hidden + 2:work + n_in + n_hidden + n_out + 2]
    grad = mem[work + n_in + n_hidden + n_out + 2:work + n_in + 2 * n_hidden + n_out + 2]
    vec = work + n_in + 2 * n_hidden + n_out + 2
    sigma = mem[vec:vec + 3]
    n_p = mem[vec + 3:vec + 6]
    n_v = mem[vec + 6:vec + 9]
    v = mem[vec + 9:vec + 12]

    ts = par[P_TS]
    gain = par[P_ACCEL_GAIN]
    started = mem[filt + 6] > 0.0
    for j in range(3):
        if started:
            accel[j] += gain * ((qd[j] - qd_prev[j]) / ts - accel[j])
        qd_prev[j] = qd[j]
    mem[filt + 6] = 1.0
    for j in range(3):
        kp = par[P_KP + j]
        kv = par[P_KV + j]
        sigma[j] = kp * (q[j] - q_ref[j]) + kv * (qd[j] - qd_ref[j])
        sigma_dot = kp * (qd[j] - qd_ref[j]) + kv * (accel[j] - qdd_ref[j])
        signal[j] = par[P_D + j] * sigma[j] + sigma_dot

    linear = par[P_LINEAR] > 0.0
    learning = par[P_LEARNING] > 0.0
    learn_first = learning and par[P_LEARN_FIRST] > 0.0
    scale_p, scale_v = par[P_OUT_SCALE], par[P_OUT_SCALE + 1]   # position block, velocity block
    w_hidden = mem[N_PAR:w_out_at].reshape((n_blocks, n_in + 1, n_hidden))
    w_out = mem[w_out_at:filt].reshape((n_blocks, n_hidden + 1, n_out))
    for b in range(n_blocks):
        for k in range(n):
            j = b * n + k
            x[k] = q[j] / par[P_XSCALE]
            x[n + k] = qd[j] / par[P_XSCALE + 1]
            x[2 * n + k] = (q_ref[j] - q[j]) / par[P_XSCALE + 2]
        x[n_in] = 1.0
        _hidden_and_net(w_hidden, w_out, b, x, o, g, n_in, n_hidden, n_out)
        for i in range(n_out):
            j = b * n + i % n
            if i < n:
                out, slope = _output(scale_p, g[i], linear)
                n_p[j] = out
                coeff = par[P_KP + j]
            else:
                out, slope = _output(scale_v, g[i], linear)
                n_v[j] = out
                coeff = par[P_KV + j]
            g[i] = par[P_ETA + j] * coeff * signal[j] * slope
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
            for i in range(n):
                n_p[b * n + i], _ = _output(scale_p, g[i], linear)
                n_v[b * n + i], _ = _output(scale_v, g[n + i], linear)

    for j in range(3):
        v[j] = (par[P_KP + j] * (n_p[j] - qd_ref[j]) + par[P_KV + j] * (n_v[j] - qdd_ref[j])
                + par[P_D + j] * sigma[j]) / par[P_KV + j]
    for r in range(3):
        tau[r] = -(par[P_MHAT + 3 * r] * v[0] + par[P_MHAT + 3 * r + 1] * v[1] + par[P_MHAT + 3 * r + 2] * v[2])
