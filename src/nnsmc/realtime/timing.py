"""The per-period timing record of a rehearsal and its figures (timing.json, docs/REALTIME.md).

Per period k, plant clock unless said: t_target (when the period was due), t_sample (when the plant
woke and sampled), t_sent (measurement sent; -1 if lost), t_reply (torque taken, even after the
deadline; -1 if none came), ctrl_received / ctrl_sent (the controller's clock), missed (no torque by
the deadline), lost (measurement dropped by an injected fault). Latency is t_reply - t_sent; the
achieved period is t_sample[k] - t_sample[k-1], and its error the distance to the nominal period.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from .._archive import Archive
from .._atomic import replacing
from ..errors import ConfigError

TIMESTAMPS = ("t_target_ns", "t_sample_ns", "t_sent_ns", "t_reply_ns", "ctrl_received_ns", "ctrl_sent_ns")


@dataclass
class PeriodLog:
    t_target_ns: np.ndarray
    t_sample_ns: np.ndarray
    t_sent_ns: np.ndarray
    t_reply_ns: np.ndarray
    ctrl_received_ns: np.ndarray
    ctrl_sent_ns: np.ndarray
    missed: np.ndarray
    lost: np.ndarray

    @classmethod
    def empty(cls, n_periods: int) -> PeriodLog:
        stamps = {name: np.full(n_periods, -1, dtype=np.int64) for name in TIMESTAMPS}
        return cls(**stamps, missed=np.zeros(n_periods, bool), lost=np.zeros(n_periods, bool))

    def first(self, periods: int) -> PeriodLog:
        """The record of the first `periods` periods."""
        return PeriodLog(**{f.name: getattr(self, f.name)[:periods].copy() for f in fields(self)})

    @property
    def periods(self) -> int:
        return len(self.t_target_ns)

    def latency_ns(self) -> np.ndarray:
        """Measurement sent to torque taken, for every period whose torque came (in time or late)."""
        ok = (self.t_sent_ns >= 0) & (self.t_reply_ns >= 0)
        return self.t_reply_ns[ok] - self.t_sent_ns[ok]

    def achieved_period_ns(self) -> np.ndarray:
        return np.diff(self.t_sample_ns)

    def save(self, path: Path) -> Path:
        with replacing(path, "wb") as file:
            np.savez_compressed(file, **{f.name: getattr(self, f.name) for f in fields(self)})
        return path

    @classmethod
    def load(cls, path: Path) -> PeriodLog:
        """The log `save` wrote; ConfigError naming the file unless it holds every field, one value a
        period (checked from its headers before anything is read, _archive.py)."""
        names = [f.name for f in fields(cls)]
        with Archive(path, "rehearsal period log") as archive:
            shapes = {name: archive.member(name).shape if name in archive.names else None for name in names}
            if len({*shapes.values()}) != 1 or len(shapes["missed"] or ()) != 1:
                raise ConfigError(f"{path} is not a rehearsal period log: its arrays {shapes} are not "
                                  f"{names}, one value a period")
            return cls(**archive.read(names))


def percentiles_us(values_ns: np.ndarray) -> dict[str, float | None]:
    """p50, p99, p99.9 and max of a set of durations, us (None for an empty set)."""
    if len(values_ns) == 0:
        return {"p50": None, "p99": None, "p999": None, "max": None}
    us = np.asarray(values_ns, dtype=np.float64) / 1e3
    p50, p99, p999 = np.percentile(us, [50, 99, 99.9])
    return {"p50": float(p50), "p99": float(p99), "p999": float(p999), "max": float(us.max())}


def longest_run(flags: np.ndarray) -> int:
    """Length of the longest run of True."""
    best = run = 0
    for flag in flags:
        run = run + 1 if flag else 0
        best = max(best, run)
    return best


def timing_summary(log: PeriodLog, period_ns: int) -> dict:
    """The timing block of timing.json."""
    replied = (log.ctrl_received_ns >= 0) & (log.ctrl_sent_ns >= 0)
    return {
        "periods": log.periods,
        "latency_us": percentiles_us(log.latency_ns()),
        "period_error_us": percentiles_us(np.abs(log.achieved_period_ns() - period_ns)),
        "wake_up_lateness_us": percentiles_us(log.t_sample_ns - log.t_target_ns),
        "controller_compute_us": percentiles_us(log.ctrl_sent_ns[replied] - log.ctrl_received_ns[replied]),
        "deadline_misses": int(log.missed.sum()),
        "deadline_miss_fraction": float(log.missed.mean()) if log.periods else 0.0,
        "max_consecutive_misses": longest_run(log.missed),
        "lost_packets": int(log.lost.sum()),
        "late_replies": int(np.sum(log.missed & (log.t_reply_ns >= 0))),
    }
