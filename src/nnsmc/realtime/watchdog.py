"""The plant's watchdog: a missed deadline holds the last torque; `max_misses` consecutive misses (20,
the rule of industrial arms) stop the run safely with a damping law."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import integer

DEFAULT_MAX_MISSES = 20
BRAKE_S = 0.2               # how long the damping law acts after a trip before the run ends


def damping_gains(torque_limits_Nm: np.ndarray, speed_limits_rad_s: np.ndarray) -> np.ndarray:
    """(n,) N m s/rad: per joint, the damping that reaches the motor's limit torque at its speed limit."""
    return np.asarray(torque_limits_Nm) / np.asarray(speed_limits_rad_s)


def damping_torque(gains: np.ndarray, qd_meas: np.ndarray) -> np.ndarray:
    """The safe stop's torque -D qd (the arm is braked, not held)."""
    return -gains * qd_meas


@dataclass
class Watchdog:
    """Counts consecutive deadline misses; `update` says when the run must stop."""

    max_misses: int = DEFAULT_MAX_MISSES
    consecutive: int = 0
    longest: int = 0

    def __post_init__(self) -> None:
        self.max_misses = integer("watchdog misses", self.max_misses, low=1)

    def update(self, missed: bool) -> bool:
        """Record one period; True when it completes max_misses misses in a row."""
        self.consecutive = self.consecutive + 1 if missed else 0
        self.longest = max(self.longest, self.consecutive)
        return self.consecutive >= self.max_misses
