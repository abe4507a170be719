"""Figures of results (matplotlib). The numerical core never imports this module.

Every plot function draws into the axes given as `ax=` (or a new figure) and returns the Figure;
none saves a file and none chooses a backend. A new figure is managed by pyplot when the caller has
imported pyplot (so `plt.show()` and notebooks display it), and is a bare `Figure` otherwise, which
needs no backend at all to be saved: that is how the command line writes its files (`write_figure`).
"""

from __future__ import annotations

import math
import multiprocessing
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ALL_COMPLETED, Future, ProcessPoolExecutor
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from .._atomic import discard_partial, replacing
from ..interrupts import signals_deferred, start_worker, stop_workers, wait_stoppable
from .result import Result


def joint_label(result: Result, j: int) -> str:
    """"joint 2 (shoulder)": the joint's number from 1 and, where the run recorded it, its name."""
    names = result.meta.get("joint_names")
    return f"joint {j + 1} ({names[j]})" if names else f"joint {j + 1}"
AIM_MM = 0.1                  # the paper's static-error aim (metrics.SETTLING_TOLERANCE_M)
LINEAR_BELOW_MM = 1e-3        # the tip-error axis is logarithmic above 1 um and linear below (zeros stay)
FORMATS = ("png", "pdf", "svg")
STOP_COLOUR = "tab:red"
_WRITING = ContextVar("writing_a_file", default=False)   # figures drawn only to be written skip pyplot


@dataclass(frozen=True)
class FigureStyle:
    """How figure files are written: format (png, pdf or svg) and resolution of raster output."""

    format: str = "png"
    dpi: int = 120

    def __post_init__(self) -> None:
        from ..errors import ConfigError

        if self.format not in FORMATS:
            raise ConfigError(f"figure format must be one of {list(FORMATS)}, got {self.format!r}")
        if not (isinstance(self.dpi, int) and 10 <= self.dpi <= 2400):
            raise ConfigError(f"figure dpi must be an integer in [10, 2400], got {self.dpi!r}")

    def path(self, folder: Path, stem: str) -> Path:
        return folder / f"{stem}.{self.format}"


def new_figure(figsize: tuple[float, float]) -> Figure:
    """A pyplot-managed figure if the caller uses pyplot, else (and always when the figure is drawn
    only to be written, write_figure) a bare Figure, which needs no backend."""
    if "matplotlib.pyplot" in sys.modules and not _WRITING.get():
        return sys.modules["matplotlib.pyplot"].figure(figsize=figsize)
    return Figure(figsize=figsize)


def axes_grid(ax, shape: tuple[int, int], figsize: tuple[float, float], **subplots) -> tuple[Figure, np.ndarray]:
    """The (rows, cols) array of axes to draw into: the caller's `ax`, or a new figure's."""
    if ax is None:
        fig = new_figure(figsize)
        return fig, np.asarray(fig.subplots(*shape, squeeze=False, **subplots))
    axes = np.asarray(ax, dtype=object).reshape(shape) if not isinstance(ax, Axes) else np.array([[ax]])
    if axes.shape != shape:
        raise ValueError(f"ax must hold {shape[0]} x {shape[1]} axes, got {axes.shape}")
    return axes.flat[0].figure, axes


def run_title(result: Result) -> str:
    """Controller (and where its gains come from), scenario, robot and plant of a run, for a figure
    title (a record older than the gains' label names the preset)."""
    meta = result.meta
    controller = meta.get("controller", {})
    name = str(controller.get("name", "?")).upper()
    preset = controller.get("options", {}).get("preset")
    gains = controller.get("gains") or (f"{preset} gains" if preset else None)
    gains = f"gains {gains}" if gains == "given" else gains
    plant = meta.get("plant")
    plant = plant.get("name", "analytic") if isinstance(plant, dict) else plant
    parts = [f"{name} ({gains})" if gains else name, f"scenario {meta.get('scenario', {}).get('name', '?')}",
             f"robot {meta.get('robot', 'default')}", f"plant {plant}"]
    return ", ".join(parts)


def _mark_payload_changes(ax: Axes, result: Result, *, label: bool) -> None:
    for change in result.meta.get("scenario", {}).get("payload_changes", []):
        ax.axvline(change["time_s"], color="0.55", lw=0.7, ls="--", zorder=1)
        if label:
            ax.annotate(f"{change['mass_kg']:.3g} kg", (change["time_s"], 0.0), xycoords=("data", "axes fraction"),
                        xytext=(2, 2), textcoords="offset points", fontsize=7, color="0.35", va="bottom")


def _mark_stop(ax: Axes, result: Result) -> None:
    """A run that was aborted: a line where it stopped and the reason."""
    if result.completed or len(result.t) == 0:
        return
    ax.axvline(result.t[-1], color=STOP_COLOUR, lw=1.0)
    ax.annotate("stopped", (result.t[-1], 0.5), xycoords=("data", "axes fraction"), xytext=(-3, 0),
                textcoords="offset points", rotation=90, ha="right", va="center", fontsize=7, color=STOP_COLOUR)


def _draw_tip_error(ax: Axes, result: Result, *, label: str | None = None, color=None,
                    events: bool = True) -> None:
    (line,) = ax.plot(result.t, 1e3 * result.tip_error, lw=0.9, label=label, color=color)
    if not result.completed:
        ax.plot(result.t[-1:], 1e3 * result.tip_error[-1:], "x", color=line.get_color(), ms=7, mew=1.5)
        limit = result.meta.get("max_tip_error_m")
        if limit is not None:
            ax.axhline(1e3 * limit, color=STOP_COLOUR, lw=0.8, ls="-.")
            ax.annotate(f"abort threshold {1e3 * limit:g} mm", (1.0, 1e3 * limit), xycoords=("axes fraction", "data"),
                        xytext=(-3, 2), textcoords="offset points", ha="right", fontsize=7, color=STOP_COLOUR)
        _mark_stop(ax, result)
    if events:
        _mark_payload_changes(ax, result, label=True)


def _tip_error_top_mm(results: Sequence[Result]) -> float:
    """Upper end of a tip-error axis: room above the largest error and any abort threshold drawn."""
    top = AIM_MM
    for res in results:
        finite = res.tip_error[np.isfinite(res.tip_error)]
        top = max(top, 1e3 * float(finite.max()) if finite.size else 0.0)
        if not res.completed and res.meta.get("max_tip_error_m") is not None:
            top = max(top, 1e3 * res.meta["max_tip_error_m"])
    return 2.5 * top


def _tip_error_axis(ax: Axes, top_mm: float) -> None:
    ax.set_yscale("symlog", linthresh=LINEAR_BELOW_MM, linscale=0.3)
    ax.set_ylim(0.0, top_mm)
    ax.axhline(AIM_MM, color="k", lw=0.7, ls=":")
    ax.grid(True, which="major", alpha=0.3)


def _as_named(results: Result | Mapping[str, Result]) -> dict[str, Result]:
    if isinstance(results, Result):
        return {results.meta.get("controller", {}).get("name", "run"): results}
    return dict(results)


def plot_tip_error(results: Result | Mapping[str, Result], *, ax: Axes | None = None,
                   title: str | None = None) -> Figure:
    """Tip error of Eq. (40) in mm against time (the paper's Figs. 6-9), one line per named result,
    on a log axis that is linear below 1 um (an exact zero stays on the plot); the 0.1 mm aim dotted,
    payload changes dashed, an aborted run marked where it stopped with the abort threshold."""
    named = _as_named(results)
    fig, axes = axes_grid(ax, (1, 1), (8, 4))
    axis = axes[0, 0]
    for i, (name, res) in enumerate(named.items()):
        _draw_tip_error(axis, res, label=name, events=i == 0)
    _tip_error_axis(axis, _tip_error_top_mm(list(named.values())))
    axis.set_ylabel("tip error e [mm]")
    axis.set_xlabel("time [s]")
    if len(named) > 1:
        axis.legend(loc="upper right", fontsize=8)
    first = next(iter(named.values()))
    axis.set_title(title if title is not None else
                   (run_title(first) if len(named) == 1 else f"tip error, scenario {first.meta['scenario']['name']}"),
                   fontsize=10)
    if ax is None:
        fig.subplots_adjust(left=0.09, right=0.98, bottom=0.12, top=0.91)
    return fig


def plot_tip_error_multiples(results: Mapping[str, Result], *, ax=None, title: str | None = None,
                             columns: int = 2) -> Figure:
    """Small multiples: one tip-error panel per named result, shared axes (readable with eight)."""
    names = list(results)
    rows = math.ceil(len(names) / columns)
    fig, axes = axes_grid(ax, (rows, columns), (9, 1.9 * rows + 0.8), sharex=True, sharey=True)
    top_mm = _tip_error_top_mm(list(results.values()))
    for axis, name in zip(axes.flat, names):
        _draw_tip_error(axis, results[name], color="tab:blue")
        _tip_error_axis(axis, top_mm)
        status = "" if results[name].completed else " (aborted)"
        axis.set_title(f"{name}{status}", fontsize=9, loc="left", pad=2)
    for axis in axes.flat[len(names):]:
        axis.set_visible(False)
    for axis in axes[:, 0]:
        axis.set_ylabel("tip error [mm]", fontsize=8)
    for axis in axes[-1]:
        axis.set_xlabel("time [s]")
    first = results[names[0]]
    fig.suptitle(title if title is not None else
                 f"tip error per controller, scenario {first.meta['scenario']['name']} "
                 f"(dotted: {AIM_MM:g} mm aim; dashed: payload changes)", fontsize=10)
    if ax is None:
        height = fig.get_figheight()
        fig.subplots_adjust(left=0.08, right=0.99, bottom=0.5 / height, top=1.0 - 0.55 / height, hspace=0.3,
                            wspace=0.06)
    return fig


def _torque_panel(ax: Axes, result: Result, j: int, limit: float | None) -> None:
    """Applied and commanded torque, scaled to the applied torque; the motor limit drawn where it is
    within view and written in the axis label in any case."""
    ax.plot(result.t, result.tau_cmd[:, j], lw=0.5, color="0.65", label="commanded")
    ax.plot(result.t, result.tau[:, j], lw=0.8, color="tab:blue", label="applied")
    applied = result.tau[:, j][np.isfinite(result.tau[:, j])]
    if applied.size:
        lo, hi = float(applied.min()), float(applied.max())
        pad = 0.08 * max(hi - lo, 1e-3 * max(abs(lo), abs(hi), 1.0))
        ax.set_ylim(lo - pad, hi + pad)
    shown = False
    if limit is not None:
        bottom, top = ax.get_ylim()
        for sign in (-1, 1):
            if bottom <= sign * limit <= top:
                ax.axhline(sign * limit, color=STOP_COLOUR, lw=0.7, ls=":")
                shown = True
    where = "dotted" if shown else "off scale"
    ax.set_ylabel("torque [N m]" if limit is None else f"torque [N m]\n(limits \u00b1{limit:g}, {where})", fontsize=8)


def plot_joints(result: Result, *, ax=None, title: str | None = None,
                torque_limits_Nm: Sequence[float] | None = None) -> Figure:
    """Per joint (rows): position q against the reference q_ref [rad], tracking error q_ref - q
    [mrad], and torque [N m] scaled to the data with the motor limits given. `ax`: n x 3 axes for n
    joints."""
    n = result.q.shape[1]
    fig, axes = axes_grid(ax, (n, 3), (12, 1.0 + 2.0 * n), sharex=True)
    limits = result.meta.get("torque_limits_Nm") if torque_limits_Nm is None else list(torque_limits_Nm)
    for j in range(n):
        axes[j, 0].plot(result.t, result.q_ref[:, j], lw=1.6, color="0.7", label="q_ref")
        axes[j, 0].plot(result.t, result.q[:, j], lw=0.8, color="tab:blue", label="q")
        axes[j, 0].set_ylabel(f"{joint_label(result, j)}\nposition [rad]", fontsize=8)
        axes[j, 1].plot(result.t, 1e3 * (result.q_ref[:, j] - result.q[:, j]), lw=0.8, color="tab:blue")
        axes[j, 1].set_ylabel("q_ref - q [mrad]", fontsize=8)
        _torque_panel(axes[j, 2], result, j, None if limits is None else float(limits[j]))
        for axis in axes[j]:
            axis.grid(True, alpha=0.3)
            _mark_payload_changes(axis, result, label=False)
            _mark_stop(axis, result)
    axes[0, 0].legend(fontsize=7, loc="lower right")
    axes[0, 2].legend(fontsize=7, loc="upper right")
    for axis in axes[n - 1]:
        axis.set_xlabel("time [s]")
    fig.suptitle(title if title is not None else f"{run_title(result)}: joints", fontsize=10)
    if ax is None:
        fig.subplots_adjust(left=0.07, right=0.99, bottom=0.07, top=0.93, hspace=0.12, wspace=0.28)
    return fig


def save_figure(fig: Figure, path: str | Path, style: FigureStyle = FigureStyle()) -> Path:
    """Write `fig` to `path` in the style's format and resolution and release it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path, "wb") as file:
        fig.savefig(file, dpi=style.dpi, format=style.format)
    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].close(fig)   # a no-op for a bare Figure
    return path


def write_figure(path: Path, style: FigureStyle, plot: Callable[..., Figure], *args, **kwargs) -> Path:
    """Draw with `plot(*args, **kwargs)` on a bare Figure and save it to `path`; lines are simplified
    to half a pixel (matplotlib's default is a ninth), which cuts a joints figure's time by a
    quarter and changes nothing visible."""
    token = _WRITING.set(True)
    try:
        with matplotlib.rc_context({"path.simplify_threshold": 0.5}):
            return save_figure(plot(*args, **kwargs), path, style)
    finally:
        _WRITING.reset(token)


class FigureQueue:
    """Draws and writes figures in worker processes while the caller goes on (drawing takes most of a
    `reproduce`); inline where processes cannot be forked or one core is all there is. The workers
    end at SIGTERM and die with the caller, even when it is killed (interrupts.start_worker).

    Use as a context manager: leaving it waits for every figure and re-raises a drawing error;
    leaving it by an exception (Ctrl-C) stops the workers at once, leaving no part of a figure.
    on_written(written, queued) is told each time a figure is written (from a thread of the pool).
    """

    def __init__(self, style: FigureStyle = FigureStyle(), workers: int | None = None,
                 on_written: Callable[[int, int], None] | None = None) -> None:
        self.style = style
        self._on_written = on_written
        self._count_written = 0
        workers = min(2, os.cpu_count() or 1) if workers is None else workers
        forkable = "fork" in multiprocessing.get_all_start_methods()
        self._pool = (ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"),
                                          initializer=start_worker, initargs=(os.getpid(),))
                      if workers > 1 and forkable else None)
        self._pending: list[Future] = []
        self.written: list[Path] = []

    def write(self, folder: Path, stem: str, plot: Callable[..., Figure], *args, **kwargs) -> Path:
        """Queue `plot(*args, **kwargs)` for folder/stem.FORMAT; returns that path."""
        path = self.style.path(folder, stem)
        self.written.append(path)
        if self._pool is None:
            write_figure(path, self.style, plot, *args, **kwargs)
            self._one_written()
        else:
            with signals_deferred():     # the workers are forked at the first figure
                future = self._pool.submit(write_figure, path, self.style, plot, *args, **kwargs)
            future.add_done_callback(lambda done: done.cancelled() or done.exception() or self._one_written())
            self._pending.append(future)
        return path

    def _one_written(self) -> None:
        self._count_written += 1
        if self._on_written is not None:
            self._on_written(self._count_written, len(self.written))

    def __enter__(self) -> FigureQueue:
        return self

    def __exit__(self, exc_type, *exc) -> None:
        finished = False
        try:
            if exc_type is None:
                wait_stoppable(set(self._pending), return_when=ALL_COMPLETED)
                for future in self._pending:
                    future.result()
            finished = True
        finally:
            if self._pool is not None and finished:
                self._pool.shutdown()
            elif self._pool is not None:
                stop_workers(self._pool)
                for path in self.written:
                    discard_partial(path)
