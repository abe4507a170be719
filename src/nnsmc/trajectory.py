"""Joint-space references: a quintic point-to-point move and a constant hold.

A Trajectory is a start pose plus moves that run one after another; between and after the moves
the reference holds still. `sample(times)` returns q_ref, qd_ref, qdd_ref, each (N, 3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import as_tuple, finite_float, positive_float, state_vector
from .errors import ConfigError

QUINTIC_PEAK_SPEED = 15.0 / 8.0  # peak of ds/dtau for s = 10 tau^3 - 15 tau^4 + 6 tau^5


def _quintic(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """s, ds/dtau, d2s/dtau2 of the minimum-jerk blend, tau clipped to [0, 1]."""
    tau = np.clip(tau, 0.0, 1.0)
    s = tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
    ds = 30.0 * tau ** 2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return s, ds, dds


def ptp_duration(q_start: np.ndarray, q_goal: np.ndarray, speed_limits_rad_s: np.ndarray) -> float:
    """Shortest quintic duration whose peak joint speed stays within the given limits."""
    return float(np.max(QUINTIC_PEAK_SPEED * np.abs(np.asarray(q_goal) - q_start) / speed_limits_rad_s))


@dataclass(frozen=True)
class PTPMove:
    """Quintic point-to-point move to `goal_rad` starting at `start_s`, lasting `duration_s`."""

    start_s: float
    duration_s: float
    goal_rad: tuple[float, float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "start_s", finite_float("start_s", self.start_s, low=0.0))
        object.__setattr__(self, "duration_s", positive_float("duration_s", self.duration_s))
        object.__setattr__(self, "goal_rad", as_tuple(state_vector("goal_rad", self.goal_rad)))

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s


@dataclass(frozen=True)
class Trajectory:
    """Start pose `q0_rad` and moves in time order (non-overlapping); no moves is a constant hold."""

    q0_rad: tuple[float, float, float]
    moves: tuple[PTPMove, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "q0_rad", as_tuple(state_vector("q0_rad", self.q0_rad)))
        object.__setattr__(self, "moves", tuple(self.moves))
        for before, after in zip(self.moves, self.moves[1:]):
            if after.start_s < before.end_s:
                raise ConfigError(f"trajectory moves overlap: one starts at {after.start_s} s before "
                                  f"the previous one ends at {before.end_s} s")

    @property
    def end_s(self) -> float:
        """Time at which the last move ends (0 for a hold)."""
        return self.moves[-1].end_s if self.moves else 0.0

    def sample(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q_ref (rad), qd_ref (rad/s), qdd_ref (rad/s^2), each (N, 3), at the given times."""
        t = np.asarray(times_s, dtype=np.float64)[:, None]
        q = np.broadcast_to(np.array(self.q0_rad), (t.shape[0], 3)).copy()
        qd = np.zeros_like(q)
        qdd = np.zeros_like(q)
        start = np.array(self.q0_rad)
        for move in self.moves:
            goal = np.array(move.goal_rad)
            delta = goal - start
            s, ds, dds = _quintic((t - move.start_s) / move.duration_s)
            active = t >= move.start_s
            q = np.where(active, start + delta * s, q)
            qd = np.where(active, delta * ds / move.duration_s, qd)
            qdd = np.where(active, delta * dds / move.duration_s ** 2, qdd)
            start = goal
        return q, qd, qdd
