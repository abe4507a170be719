"""Faults injected on the plant's side of the link, drawn from a seed before the run, so that a test
knows exactly which periods they hit.

A lost period's measurement is never sent (the controller does not see it, so no torque comes back).
Every reply is held back by delay_us plus a jitter drawn uniformly from [-jitter_us, +jitter_us]
(never below zero) before the plant takes it: the round trip grows by that much.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import checked, finite_float, integer
from ..errors import ConfigError


@dataclass(frozen=True)
class Faults:
    """delay_us >= 0, jitter_us >= 0 (us), loss: probability in [0, 1) that a period's measurement is
    lost; seed of the draws."""

    delay_us: float = 0.0
    jitter_us: float = 0.0
    loss: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        checked(self, "delay_us", finite_float, low=0.0)
        checked(self, "jitter_us", finite_float, low=0.0)
        loss = checked(self, "loss", finite_float, low=0.0)
        if loss >= 1.0:
            raise ConfigError(f"loss must be a probability below 1, got {loss}")
        checked(self, "seed", integer, low=0)

    @property
    def any(self) -> bool:
        return self.delay_us > 0 or self.jitter_us > 0 or self.loss > 0

    def lost(self, n_periods: int) -> np.ndarray:
        """(n,) bool: which periods' measurements are lost."""
        rng = np.random.default_rng([self.seed, 0x1055])
        return rng.random(n_periods) < self.loss

    def reply_delays_ns(self, n_periods: int) -> np.ndarray:
        """(n,) int64: how long each period's reply is held back, ns."""
        rng = np.random.default_rng([self.seed, 0xDE1A])
        delays_us = np.full(n_periods, self.delay_us)
        if self.jitter_us > 0:
            delays_us += rng.uniform(-self.jitter_us, self.jitter_us, n_periods)
        return np.round(1e3 * np.maximum(delays_us, 0.0)).astype(np.int64)
