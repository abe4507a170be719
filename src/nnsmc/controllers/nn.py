"""The on-line neural network of the controllers (Fig. 1, Eq. 23-24 and 33-34).

A bank of B independent two-layer networks of equal shape: sigmoid hidden layer, output layer with
activation g scaled per output, N_i = s_i g(net_i): g linear (N_i = s_i net_i) or the bipolar sigmoid
(N_i = s_i tanh(net_i), bounded by +-s_i), trained on-line.
Biases are weights on a constant input 1 and learn with the same rule. Weights are plain arrays:

    w_hidden (B, H, I + 1)   hidden weights, last column the bias
    w_out    (B, O, H + 1)   output weights, last column the bias b_i of Eq. (24)

Learning (one gradient step of E = 1/2 ||G (Z - N)||^2 with Z frozen): given the output signals
delta (B, O) = eta * G^T (D sigma + sigma_dot) split per output,

    Delta w_out[i, j]    = delta_i g'(net_i) o_j                              (Eq. 23 / 33)
    Delta w_hidden[j, l] = (sum_i delta_i g'(net_i) w_out[i, j]) o_j (1 - o_j) x_l   (back-propagation)

with g'(net_i) read as dN_i/dnet_i, the output scale s_i included.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..errors import ConfigError

OUTPUT_ACTIVATIONS = ("linear", "tanh")


class Pass(NamedTuple):
    """The activations of one forward pass, kept for the learning step."""

    x: np.ndarray       # (B, I + 1) scaled inputs with the constant 1 appended
    o: np.ndarray       # (B, H + 1) hidden outputs with the constant 1 appended
    slope: np.ndarray   # (B, O) g'(net_i) of the output layer
    out: np.ndarray     # (B, O) network outputs N


def init_weights(rng: np.random.Generator, n_blocks: int, n_in: int, n_hidden: int, n_out: int,
                 init_range: float) -> tuple[np.ndarray, np.ndarray]:
    """Weights uniform in [-init_range, init_range] (the paper: [-1, 1]), drawn hidden then output."""
    if n_hidden < 1:
        raise ConfigError(f"hidden must be >= 1, got {n_hidden}")
    w_hidden = rng.uniform(-init_range, init_range, size=(n_blocks, n_hidden, n_in + 1))
    w_out = rng.uniform(-init_range, init_range, size=(n_blocks, n_out, n_hidden + 1))
    return w_hidden, w_out


def _sigmoid(x: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):          # exp(-x) = inf for x < -709 gives 0, as it should
        return 1.0 / (1.0 + np.exp(-x))


def forward(w_hidden: np.ndarray, w_out: np.ndarray, x: np.ndarray, linear_output: bool,
            output_scale: np.ndarray) -> Pass:
    """Outputs N (B, O) for scaled inputs x (B, I) and output scales s (O,), and the activations
    needed to learn."""
    n_blocks = x.shape[0]
    ones = np.ones((n_blocks, 1))
    x1 = np.concatenate((x, ones), axis=1)
    hidden = _sigmoid(np.einsum("bhi,bi->bh", w_hidden, x1))
    o1 = np.concatenate((hidden, ones), axis=1)
    net = np.einsum("boh,bh->bo", w_out, o1)
    if linear_output:
        return Pass(x1, o1, np.broadcast_to(output_scale, net.shape), output_scale * net)
    t = np.tanh(net)
    return Pass(x1, o1, output_scale * (1.0 - t * t), output_scale * t)


def learn(w_hidden: np.ndarray, w_out: np.ndarray, p: Pass, delta: np.ndarray) -> None:
    """Apply one learning step in place for the output signals delta (B, O) (rate included)."""
    g = delta * p.slope                                            # (B, O)
    back = np.einsum("bo,boh->bh", g, w_out[:, :, :-1])            # through the pre-update w_out
    hidden = p.o[:, :-1]
    w_out += g[:, :, None] * p.o[:, None, :]
    w_hidden += (back * hidden * (1.0 - hidden))[:, :, None] * p.x[:, None, :]
