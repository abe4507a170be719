"""Figures of results (matplotlib, headless). The numerical core never imports this module."""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .result import Result  # noqa: E402

JOINT_LABELS = ("joint 1 (waist)", "joint 2 (shoulder)", "joint 3 (elbow)")


def _mark_events(ax, result: Result) -> None:
    for change in result.meta["scenario"].get("payload_changes", []):
        ax.axvline(change["time_s"], color="0.6", lw=0.8, ls="--")


def plot_tip_error(results: dict[str, Result], path: str | Path, *, title: str = "",
                   log_scale: bool = True) -> Path:
    """Tip error of Eq. (40) against time, in mm, one line per named result (the paper's Figs. 6-9)."""
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True, height_ratios=(2, 1))
    for name, res in results.items():
        axes[0].plot(res.t, 1e3 * res.tip_error, lw=1.0, label=name)
        axes[1].plot(res.t, res.payload_kg, lw=1.0, label=name)
    if log_scale:
        axes[0].set_yscale("log")
        axes[0].axhline(0.1, color="k", lw=0.8, ls=":", label="0.1 mm aim")
    axes[0].set_ylabel("tip error e [mm]")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].grid(True, which="both", alpha=0.3)
    axes[1].set_ylabel("payload [kg]")
    axes[1].set_xlabel("time [s]")
    axes[1].grid(True, alpha=0.3)
    for ax in axes:
        _mark_events(ax, next(iter(results.values())))
    if title:
        axes[0].set_title(title)
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.08, top=0.94, hspace=0.12)
    return save_figure(fig, path)


def plot_joints(result: Result, path: str | Path, *, title: str = "",
                torque_limits_Nm: Sequence[float] | None = None) -> Path:
    """Per joint: tracking error q_ref - q (mrad) and applied torque with the motor limits."""
    fig, axes = plt.subplots(3, 2, figsize=(11, 7), sharex=True)
    for j in range(3):
        axes[j, 0].plot(result.t, 1e3 * (result.q_ref[:, j] - result.q[:, j]), lw=0.8)
        axes[j, 0].set_ylabel(f"{JOINT_LABELS[j]}\nerror [mrad]", fontsize=8)
        axes[j, 1].plot(result.t, result.tau_cmd[:, j], lw=0.6, color="0.7", label="commanded")
        axes[j, 1].plot(result.t, result.tau[:, j], lw=0.8, label="applied")
        if torque_limits_Nm is not None:
            for sign in (-1, 1):
                axes[j, 1].axhline(sign * torque_limits_Nm[j], color="r", lw=0.6, ls=":")
        axes[j, 1].set_ylabel("torque [N m]", fontsize=8)
        for ax in axes[j]:
            ax.grid(True, alpha=0.3)
            _mark_events(ax, result)
    axes[0, 1].legend(fontsize=7, loc="upper right")
    axes[2, 0].set_xlabel("time [s]")
    axes[2, 1].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.07, top=0.93, hspace=0.15, wspace=0.2)
    return save_figure(fig, path)


def save_figure(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


class FigureQueue:
    """Draws figures in worker processes while the caller goes on (drawing takes most of a
    `reproduce`); inline where processes cannot be forked or one core is all there is.

    Use as a context manager: leaving it waits for every figure and re-raises a drawing error.
    """

    def __init__(self, workers: int | None = None) -> None:
        workers = min(2, os.cpu_count() or 1) if workers is None else workers
        forkable = "fork" in multiprocessing.get_all_start_methods()
        self._pool = (ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"))
                      if workers > 1 and forkable else None)
        self._pending: list[Future] = []

    def draw(self, plot: Callable[..., Path], *args, **kwargs) -> None:
        if self._pool is None:
            plot(*args, **kwargs)
        else:
            self._pending.append(self._pool.submit(plot, *args, **kwargs))

    def __enter__(self) -> FigureQueue:
        return self

    def __exit__(self, *exc) -> None:
        try:
            for future in self._pending:
                future.result()
        finally:
            if self._pool is not None:
                self._pool.shutdown(cancel_futures=True)
