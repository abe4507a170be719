"""The `pytorch` anchor: one NNSMC step (learn + law) written in PyTorch on the CPU, as a researcher would
write it without nnsmc, against nnsmc's compiled step on the same state (the `bench` extra).

`TorchNNSMC` copies an nnsmc controller's gains, nominal inertia and initial weights and runs the same
equations (nnsmc/controllers/nnsmc.py, nn.py) in float64 tensors: the acceleration estimate by a
filtered difference, sigma and sigma_dot (Eq. 22), the network's forward pass, the learning step as
autograd's gradient of sum(delta * N) added to the weights (delta = eta G^T (D sigma + sigma_dot),
Eq. 23 / 33, back-propagated through the pre-update output weights, as nn.learn does), and the law
u = -Mhat Kv^-1 [Kp (N_p - qd_ref) + Kv (N_v - qdd_ref) + D sigma] (Eq. 19 / 29).
"""

from __future__ import annotations

import numpy as np
import torch

from ...controllers import make_controller
from ...model.robot import Robot
from ...sampling import lowpass_gain
from ...sim.scenarios import scenario
from .timing import alternated, wall

torch.set_num_threads(1)       # one step of a few hundred flops: threads only add overhead


class TorchNNSMC:
    """The step of an nnsmc NNSMC controller (constant Mhat, no computation delay) in PyTorch."""

    def __init__(self, controller) -> None:
        o = controller.options
        if (o.nominal_inertia == "configuration" and not controller.simplified) or o.compute_delay_samples:
            raise ValueError("the PyTorch anchor covers the constant nominal inertia without a computation delay")
        as_tensor = lambda a: torch.tensor(np.array(a, dtype=float), dtype=torch.float64)
        self.kp, self.kv, self.d, self.eta = (as_tensor(g) for g in (controller.kp, controller.kv, controller.d,
                                                                      controller.eta))
        self.m_hat = as_tensor(controller.m_hat)
        self.blocks = torch.as_tensor(controller.blocks)
        self.per_block = controller.blocks.shape[1]
        self.x_scale = as_tensor(np.repeat(np.array(o.input_scale), self.per_block))
        self.out_scale = as_tensor(np.repeat(np.array(o.output_scale), self.per_block))
        self.w_hidden = as_tensor(controller.w_hidden).requires_grad_()     # (B, H, I + 1)
        self.w_out = as_tensor(controller.w_out).requires_grad_()           # (B, O, H + 1)
        self.ts = float(controller.sample_time_s)
        self.gain = lowpass_gain(o.accel_cutoff_hz, self.ts)
        self.linear = o.output_activation == "linear"
        self.learning, self.learn_first = o.learning, o.learning_order == "learn_first"
        self.qd_prev: torch.Tensor | None = None
        self.accel = torch.zeros(len(controller.kp), dtype=torch.float64)

    def outputs(self, q, qd, q_ref) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The networks' outputs (B, O) and N_p, N_v (n each) in joint order."""
        b = self.blocks
        x = torch.cat((q[b], qd[b], (q_ref - q)[b]), dim=1) / self.x_scale
        ones = torch.ones(x.shape[0], 1, dtype=torch.float64)
        hidden = torch.sigmoid(torch.einsum("bhi,bi->bh", self.w_hidden, torch.cat((x, ones), dim=1)))
        net = torch.einsum("boh,bh->bo", self.w_out, torch.cat((hidden, ones), dim=1))
        out = self.out_scale * (net if self.linear else torch.tanh(net))
        n_p = torch.empty(len(q), dtype=torch.float64)
        n_v = torch.empty(len(q), dtype=torch.float64)
        n_p[b] = out[:, :self.per_block]
        n_v[b] = out[:, self.per_block:]
        return out, n_p, n_v

    def step(self, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
        """The torque (n,) for NumPy inputs, as nnsmc's Controller.step takes them."""
        q, qd, q_ref, qd_ref, qdd_ref = (torch.from_numpy(a) for a in (q, qd, q_ref, qd_ref, qdd_ref))
        if self.qd_prev is not None:
            self.accel = self.accel + self.gain * ((qd - self.qd_prev) / self.ts - self.accel)
        self.qd_prev = qd.clone()
        sigma = self.kp * (q - q_ref) + self.kv * (qd - qd_ref)
        sigma_dot = self.kp * (qd - qd_ref) + self.kv * (self.accel - qdd_ref)
        out, n_p, n_v = self.outputs(q, qd, q_ref)
        if self.learning:
            scaled = self.eta * (self.d * sigma + sigma_dot)
            delta = torch.cat(((self.kp * scaled)[self.blocks], (self.kv * scaled)[self.blocks]), dim=1)
            self.w_hidden.grad = self.w_out.grad = None
            (delta * out).sum().backward()
            with torch.no_grad():
                self.w_hidden += self.w_hidden.grad
                self.w_out += self.w_out.grad
            if self.learn_first:
                out, n_p, n_v = self.outputs(q, qd, q_ref)
        with torch.no_grad():
            v = self.kp * (n_p - qd_ref) + self.kv * (n_v - qdd_ref) + self.d * sigma
            return (-self.m_hat @ (v / self.kv)).numpy()


def inputs(robot: Robot, steps: int) -> list[tuple[np.ndarray, ...]]:
    """`steps` samples of the `paper` reference with a measured state off it by a few mrad."""
    t = 0.002 * np.arange(steps)[:, None]
    q_ref, qd_ref, qdd_ref = scenario("paper", robot=robot).trajectory.sample(t[:, 0])
    phase = np.random.default_rng(1).uniform(0, 2 * np.pi, robot.n_joints)
    w = 2 * np.pi * 1.5
    q, qd = q_ref + 0.005 * np.sin(w * t + phase), qd_ref + 0.005 * w * np.cos(w * t + phase)
    return [tuple(np.ascontiguousarray(a[i]) for a in (q, qd, q_ref, qd_ref, qdd_ref)) for i in range(steps)]


def compare(robot: Robot, controller: str, steps: int, rounds: int) -> dict:
    """Time per step of each (median of `rounds` alternated passes over the same `steps` inputs, each from
    a fresh controller of seed 0), their ratio, and the largest torque difference over the first pass."""
    samples = inputs(robot, steps)
    fresh = lambda: make_controller(controller, robot, 0, sample_time_s=0.002)
    ours = fresh()
    theirs = TorchNNSMC(ours)
    ours_tau = np.array([ours.step(*s) for s in samples])
    torch_tau = np.array([theirs.step(*s) for s in samples])

    def per_step(make) -> float:
        """A pass over the samples by a fresh stepper (made before the clock starts), s a step."""
        stepper = make()

        def run() -> None:
            for s in samples:
                stepper.step(*s)
        return wall(run) / steps

    us = {name: 1e6 * t for name, t in alternated({"nnsmc": lambda: per_step(fresh),
                                                   "torch": lambda: per_step(lambda: TorchNNSMC(fresh()))},
                                                  rounds).items()}
    scale = float(np.max(np.abs(ours_tau)))
    return {"arm": robot.name, "controller": controller, "steps": steps, "nnsmc_us": us["nnsmc"],
            "torch_us": us["torch"], "torch_over_nnsmc": us["torch"] / us["nnsmc"],
            "max_torque_difference_Nm": float(np.max(np.abs(ours_tau - torch_tau))), "max_torque_Nm": scale,
            "torch": torch.__version__}
