"""The rehearsal's figure: latency and achieved-period histograms on log axes, and the latency of
every period over time with the deadline and each missed period marked."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.plotting import new_figure, save_figure
from .timing import PeriodLog


def _log_bins(values_us: np.ndarray, floor_us: float = 1.0) -> np.ndarray:
    lo = max(floor_us, float(values_us.min())) if len(values_us) else floor_us
    hi = max(lo * 10, float(values_us.max())) if len(values_us) else 10 * floor_us
    return np.geomspace(lo, hi * 1.01, 60)


def plot_timing(log: PeriodLog, period_ns: int, deadline_ns: int, path: str | Path, *, title: str = "") -> Path:
    latency_us = log.latency_ns() / 1e3
    achieved_us = log.achieved_period_ns() / 1e3
    fig = new_figure((11, 7))
    grid = fig.add_gridspec(2, 2, height_ratios=(1, 1))
    ax_lat, ax_per, ax_time = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, :])
    if len(latency_us):
        ax_lat.hist(latency_us, bins=_log_bins(latency_us))
    ax_lat.axvline(deadline_ns / 1e3, color="r", lw=0.8, ls="--", label="torque deadline")
    ax_lat.set(xscale="log", yscale="log", xlabel="latency: measurement sent to torque taken [us]",
               ylabel="periods")
    ax_lat.legend(fontsize=8)
    if len(achieved_us):
        ax_per.hist(achieved_us, bins=_log_bins(achieved_us))
    ax_per.axvline(period_ns / 1e3, color="k", lw=0.8, ls=":", label="nominal period")
    ax_per.set(xscale="log", yscale="log", xlabel="achieved period [us]", ylabel="periods")
    ax_per.legend(fontsize=8)
    t_s = (log.t_target_ns - log.t_target_ns[0]) / 1e9 if log.periods else np.zeros(0)
    ok = (log.t_sent_ns >= 0) & (log.t_reply_ns >= 0)
    ax_time.plot(t_s[ok], (log.t_reply_ns[ok] - log.t_sent_ns[ok]) / 1e3, ".", ms=1.5, label="latency")
    ax_time.axhline(deadline_ns / 1e3, color="r", lw=0.8, ls="--", label="torque deadline")
    missed = np.nonzero(log.missed)[0]
    if missed.size:
        ax_time.vlines(t_s[missed], 0, 1, transform=ax_time.get_xaxis_transform(), color="r", lw=0.6,
                       alpha=0.6, label=f"missed ({missed.size})")
    ax_time.set(xlabel="time [s]", ylabel="latency [us]")
    if ok.any():
        ax_time.set_yscale("log")
    ax_time.legend(fontsize=8, loc="upper right")
    for ax in (ax_lat, ax_per, ax_time):
        ax.grid(True, which="both", alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.08, top=0.92, hspace=0.35, wspace=0.2)
    return save_figure(fig, path)
