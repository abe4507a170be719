"""What a sweep's table says: per controller the spread of each key metric and the share of runs
that reach the paper's 0.1 mm aim at rest (report.md), the axis combinations closest to the paper's
figures (for runs of the `paper` scenario), box plots of the metric distributions per controller, and
each metric against each varied numeric axis."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ..._atomic import write_file
from ...analysis.metrics import SETTLING_TOLERANCE_M
from ...analysis.paper import MISSING_DECADES
from ...analysis.plotting import FigureQueue, FigureStyle, axes_grid
from ...analysis.report_page import write_report_page
from .spec import Sweep

AIM_MM = 1e3 * SETTLING_TOLERANCE_M
KEY_METRICS = {"steady_state_error_mm": "steady-state error [mm]", "ptp_peak_error_mm": "PTP peak error [mm]",
               "load_peak_error_max_mm": "largest load-change peak error [mm]", "rms_error_mm": "RMS tip error [mm]"}
NOT_AXES = ("controller", "seed")
GRID_LIMIT = 12               # an axis with more distinct values is drawn as random draws
RANDOM_BINS = 8
COLOURS = [f"C{i}" for i in range(10)]
TABLE_LABELS = {"controller_options": "controller option", "gain_scale": "gain factor", "scenario": "scenario",
                "plant": "plant", "sensor": "sensor"}
UNIT_SUFFIXES = {"_hz": "Hz", "_kg": "kg", "_s": "s", "_rad": "rad", "_m": "m", "_nm": "N m"}


def with_derived(frame: pd.DataFrame) -> pd.DataFrame:
    """Adds `completed` (ran to the end without error), `load_peak_error_max_mm` and `reached_aim`
    (completed with a steady-state error at or below 0.1 mm)."""
    frame = frame.copy()
    frame["completed"] = frame["error"].fillna("") == ""
    loads = [c for c in frame if c.startswith("load_peak_error_mm_")]
    frame["load_peak_error_max_mm"] = frame[loads].max(axis=1) if loads else np.nan
    for name in KEY_METRICS:
        if name not in frame:
            frame[name] = np.nan
    frame["reached_aim"] = frame["completed"] & (frame["steady_state_error_mm"] <= AIM_MM)
    return frame


def numeric_axes(frame: pd.DataFrame, axes: list[str]) -> list[str]:
    return [a for a in axes if a not in NOT_AXES and a in frame
            and pd.api.types.is_numeric_dtype(frame[a]) and frame[a].nunique() > 1]


def _spread(values: pd.Series) -> str:
    values = values.dropna()
    if values.empty:
        return "n/a"
    p10, p50, p90 = np.percentile(values, [10, 50, 90])
    return f"{p50:.3g} ({p10:.3g}-{p90:.3g})"


def report_markdown(frame: pd.DataFrame, axes: list[str], title: str) -> str:
    """Per controller: runs, failures, share reaching the aim and median (10th-90th percentile) of
    each key metric over completed runs; then the share reaching the aim per value of each axis.
    `frame`: the table with_derived."""
    lines = [f"# {title}", "", f"{len(frame)} runs. Spread: median (10th-90th percentile) over the runs "
             f"that completed; aim: steady-state tip error at most {AIM_MM:g} mm.", "",
             "| controller | runs | failed or diverged | reached aim | " + " | ".join(KEY_METRICS.values()) + " |",
             "|---|---|---|---|" + "---|" * len(KEY_METRICS)]
    for name, group in frame.groupby("controller", sort=False):
        done = group[group["completed"]]
        lines.append(f"| {name} | {len(group)} | {int((~group['completed']).sum())} | "
                     f"{group['reached_aim'].mean():.0%} | "
                     + " | ".join(_spread(done[m]) for m in KEY_METRICS) + " |")
    for axis in numeric_axes(frame, axes):
        table = frame.pivot_table(index=axis, columns="controller", values="reached_aim", aggfunc="mean",
                                  sort=True)
        lines += ["", f"## Share reaching the aim against `{axis}`", "",
                  f"| {axis} | " + " | ".join(str(c) for c in table.columns) + " |",
                  "|---|" + "---|" * len(table.columns)]
        for value, row in table.iterrows():
            lines.append(f"| {value:g} | " + " | ".join(f"{v:.0%}" for v in row) + " |")
    lines += closest_to_paper(frame, axes)
    return "\n".join(lines) + "\n"


CLOSEST_SHOWN = 10


def closest_to_paper(frame: pd.DataFrame, axes: list[str]) -> list[str]:
    """Report lines ranking the combinations of the axes other than controller and seed by the mean,
    over their controllers and seeds, of the distance to the paper's figures (analysis/paper.py); none when
    the table has no `paper_distance` or no such axis."""
    settings = [a for a in axes if a not in NOT_AXES and a in frame]
    if "paper_distance" not in frame or not settings or frame["paper_distance"].isna().all():
        return []
    scored = frame.assign(paper_distance=frame["paper_distance"].fillna(MISSING_DECADES))  # failed runs
    table = scored.pivot_table(index=settings, columns="controller", values="paper_distance", aggfunc="mean")
    table["mean"] = table.mean(axis=1)
    best = table.sort_values("mean").head(CLOSEST_SHOWN)
    names = [c for c in table.columns if c != "mean"]
    lines = ["", "## Closest to the paper's figures", "",
             f"Mean distance in decades to every figure the paper reports (docs/RESULTS.md), over the "
             f"controllers and seeds of each combination of {', '.join(f'`{a}`' for a in settings)}; "
             f"the {len(best)} closest of {len(table)}.", "",
             "| " + " | ".join(settings) + " | mean | " + " | ".join(map(str, names)) + " |",
             "|" + "---|" * (len(settings) + 1 + len(names))]
    for key, row in best.iterrows():
        key = key if isinstance(key, tuple) else (key,)
        lines.append("| " + " | ".join(str(v) for v in key) + f" | {row['mean']:.3f} | "
                     + " | ".join(f"{row[n]:.3f}" for n in names) + " |")
    return lines


def axis_label(name: str) -> str:
    """A sweep axis as a readable label: "plant.mass_scale" -> "plant: mass scale",
    "controller_options.accel_cutoff_hz" -> "controller option: accel cutoff [Hz]"."""
    table, _, option = name.rpartition(".")
    for suffix, unit in UNIT_SUFFIXES.items():
        if option.endswith(suffix):
            option = f"{option[: -len(suffix)]} [{unit}]"
            break
    words = option.replace("_", " ")
    return f"{TABLE_LABELS.get(table, table)}: {words}" if table else words


def log_axes(sweep: Sweep) -> set[str]:
    """Axes drawn on a log scale: log-uniform draws, and grids of positive values spanning a factor of
    8 or more (such grids are geometric, as the gain factors 0.25 .. 4 are)."""
    logs = {name for name, spec in sweep.random_axes.items() if "loguniform" in spec}
    for name, values in sweep.grid.items():
        numbers = [v for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)]
        if numbers and len(numbers) == len(values) and min(numbers) > 0 and max(numbers) >= 8 * min(numbers):
            logs.add(name)
    return logs


def plot_distributions(frame: pd.DataFrame, *, ax=None) -> Figure:
    """Box plots of the key metrics per controller (completed runs), log scale; `frame` with_derived;
    `ax`: 2 x 2 axes."""
    done = frame[frame["completed"]]
    names = list(dict.fromkeys(frame["controller"]))
    fig, axes = axes_grid(ax, (2, 2), (10, 7))
    for axis, (metric, label) in zip(axes.flat, KEY_METRICS.items()):
        data = [done.loc[done["controller"] == n, metric].dropna().to_numpy() for n in names]
        axis.boxplot([d if len(d) else [np.nan] for d in data], tick_labels=names, showfliers=True)
        axis.set_yscale("log")
        axis.set_ylabel(label, fontsize=9)
        axis.tick_params(axis="x", labelsize=8, labelrotation=30 if len(names) > 4 else 0)
        axis.grid(True, which="both", alpha=0.3)
        if metric == "steady_state_error_mm":
            axis.axhline(AIM_MM, color="k", lw=0.8, ls=":")
    fig.suptitle(f"metric distributions over {len(frame)} runs ({len(frame) - len(done)} failed or diverged; "
                 f"dotted: {AIM_MM:g} mm aim)", fontsize=10)
    if ax is None:
        fig.tight_layout()
    return fig


def _bins(values: pd.Series, log: bool, count: int) -> np.ndarray:
    lo, hi = float(values.min()), float(values.max())
    return np.geomspace(lo, hi, count + 1) if log else np.linspace(lo, hi, count + 1)


def plot_against_axis(frame: pd.DataFrame, axis: str, *, log: bool = False, ax=None) -> Figure:
    """Steady-state error and share reaching the aim against one axis, per controller; `frame`
    with_derived; `ax`: 2 axes. A grid axis: the median over the runs at each value with the
    10th-90th percentile band. A random axis (more than GRID_LIMIT values): every run as a point and
    the median and band over bins of the axis, never a line through the draws."""
    fig, axes = axes_grid(ax, (2, 1), (8, 6.5), sharex=True)
    top, bottom = axes[:, 0]
    drawn = frame[frame[axis].notna()]
    drawn = drawn[drawn[axis] > 0] if log else drawn
    random = drawn[axis].nunique() > GRID_LIMIT
    key = (pd.cut(drawn[axis], _bins(drawn[axis], log, RANDOM_BINS), include_lowest=True) if random
           else drawn[axis])
    for (name, group), colour in zip(drawn.groupby("controller", sort=False), COLOURS):
        done = group[group["completed"]]
        if random:
            top.plot(done[axis], done["steady_state_error_mm"], ".", ms=3, alpha=0.35, color=colour)
        by = done.groupby(key.loc[done.index], observed=True)["steady_state_error_mm"]
        centre = (by.apply(lambda g: float(np.median(drawn.loc[g.index, axis]))) if random
                  else pd.Series(by.median().index, index=by.median().index)).to_numpy(dtype=float)
        top.plot(centre, by.median().to_numpy(), "-o", ms=3, color=colour, label=str(name))
        top.fill_between(centre, by.quantile(0.1).to_numpy(), by.quantile(0.9).to_numpy(), color=colour,
                         alpha=0.18, lw=0)
        share = group.groupby(key.loc[group.index], observed=True)["reached_aim"]
        share_centre = (share.apply(lambda g: float(np.median(drawn.loc[g.index, axis]))) if random
                        else pd.Series(share.mean().index, index=share.mean().index)).to_numpy(dtype=float)
        bottom.plot(share_centre, share.mean().to_numpy(), "-o", ms=3, color=colour, label=str(name))
    top.set_yscale("log")
    top.axhline(AIM_MM, color="k", lw=0.8, ls=":")
    top.set_ylabel("steady-state error [mm]\n(median, 10th-90th percentile)", fontsize=9)
    top.legend(fontsize=8, ncols=2)
    bottom.set_ylabel("share reaching the aim" + (" (per bin)" if random else ""), fontsize=9)
    bottom.set_ylim(-0.05, 1.05)
    bottom.set_xlabel(axis_label(axis))
    for panel in (top, bottom):
        if log:
            panel.set_xscale("log")
        panel.grid(True, which="both", alpha=0.3)
    if not random:
        values = sorted(drawn[axis].unique())
        bottom.set_xticks(values, [f"{v:g}" for v in values], minor=False)
        bottom.set_xticks([], minor=True)
    top.set_title(f"against {axis_label(axis)}" + (f" ({len(drawn)} random draws, {RANDOM_BINS} bins)" if random
                                                   else ""), fontsize=10)
    if ax is None:
        fig.tight_layout()
    return fig


def write_report(frame: pd.DataFrame, axes: list[str], out: Path, title: str, *, log: set[str] = frozenset(),
                 style: FigureStyle = FigureStyle(), configuration: Any = None) -> Path:
    """report.md, the figures and report.html (with `configuration`, the sweep) into `out` (axes in
    `log` on a log scale); returns the Markdown report's path."""
    frame = with_derived(frame)
    path = out / "report.md"
    write_file(path, report_markdown(frame, axes, title))
    with FigureQueue(style) as figures:
        figures.write(out, "distributions", plot_distributions, frame)
        for axis in numeric_axes(frame, axes):
            figures.write(out, f"against_{axis.replace('.', '_')}", plot_against_axis, frame, axis, log=axis in log)
    write_report_page(out, title=title.replace("`", ""), reports=[path], figures=figures.written,
                      configuration=configuration)
    return path
