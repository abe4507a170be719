"""What a sweep's table says: per controller the spread of each key metric and the share of runs
that reach the paper's 0.1 mm aim at rest (report.md), the axis combinations closest to the paper's
figures (for runs of the `paper` scenario), box plots of the metric distributions per controller, and
each metric against each varied numeric axis."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..metrics import SETTLING_TOLERANCE_M
from ..paper import MISSING_DECADES
from ..plotting import FigureQueue, plt, save_figure

AIM_MM = 1e3 * SETTLING_TOLERANCE_M
KEY_METRICS = {"steady_state_error_mm": "steady-state error [mm]", "ptp_peak_error_mm": "PTP peak error [mm]",
               "load_peak_error_max_mm": "largest load-change peak error [mm]", "rms_error_mm": "RMS tip error [mm]"}
NOT_AXES = ("controller", "seed")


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
    over their controllers and seeds, of the distance to the paper's figures (paper.py); none when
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


def plot_distributions(frame: pd.DataFrame, path: Path) -> Path:
    """Box plots of the key metrics per controller (completed runs), log scale; `frame` with_derived."""
    done = frame[frame["completed"]]
    names = list(dict.fromkeys(frame["controller"]))
    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    for ax, (metric, label) in zip(axes.flat, KEY_METRICS.items()):
        data = [done.loc[done["controller"] == n, metric].dropna().to_numpy() for n in names]
        ax.boxplot([d if len(d) else [np.nan] for d in data], tick_labels=names, showfliers=True)
        ax.set_yscale("log")
        ax.set_ylabel(label, fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        if metric == "steady_state_error_mm":
            ax.axhline(AIM_MM, color="k", lw=0.8, ls=":")
    fig.suptitle(f"metric distributions over {len(frame)} runs ({len(frame) - len(done)} failed or diverged)")
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.06, top=0.93, hspace=0.25, wspace=0.25)
    return save_figure(fig, path)


def plot_against_axis(frame: pd.DataFrame, axis: str, path: Path) -> Path:
    """Median steady-state error and share reaching the aim against one axis, a line per controller;
    `frame` with_derived."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for name, group in frame.groupby("controller", sort=False):
        by_value = group.groupby(axis)
        median = by_value.apply(lambda g: g.loc[g["completed"], "steady_state_error_mm"].median(),
                                include_groups=False)
        top.plot(median.index, median.to_numpy(), marker="o", label=str(name))
        bottom.plot(by_value["reached_aim"].mean(), marker="o", label=str(name))
    top.set_yscale("log")
    top.axhline(AIM_MM, color="k", lw=0.8, ls=":")
    top.set_ylabel("median steady-state error [mm]")
    top.legend(fontsize=8)
    bottom.set_ylabel("share reaching the aim")
    bottom.set_ylim(-0.05, 1.05)
    bottom.set_xlabel(axis)
    for ax in (top, bottom):
        ax.grid(True, which="both", alpha=0.3)
    fig.subplots_adjust(left=0.11, right=0.98, bottom=0.09, top=0.97, hspace=0.1)
    return save_figure(fig, path)


def write_report(frame: pd.DataFrame, axes: list[str], out: Path, title: str) -> Path:
    """report.md and the figures into `out`; returns the report's path."""
    frame = with_derived(frame)
    path = out / "report.md"
    path.write_text(report_markdown(frame, axes, title))
    with FigureQueue() as figures:
        figures.draw(plot_distributions, frame, out / "distributions.png")
        for axis in numeric_axes(frame, axes):
            figures.draw(plot_against_axis, frame, axis, out / f"against_{axis.replace('.', '_')}.png")
    return path
