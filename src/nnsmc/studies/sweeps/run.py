"""Running a sweep: validate every run before any work, skip the runs a previous attempt finished,
execute the rest, write each row as it arrives, then the tables, the figures and the report."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from ...analysis.plotting import FigureStyle
from ...errors import ConfigError
from ..outputs import FolderLock
from .executors import DaskCluster, LocalPool
from .report import log_axes, write_report
from .runner import run_one
from .spec import Run, Sweep, prepare
from .store import SweepStore

Progress = Callable[[dict], None]
MAX_PLAN_RUNS = 1_000_000    # a plan of this size takes about 0.7 GB and 6 s to expand


@dataclass
class SweepOutcome:
    table: pd.DataFrame
    planned: int
    ran: int          # runs executed by this call (the rest were finished before)
    failed: int       # rows with an error among all finished runs
    interrupted: bool
    report: Path | None


def check_size(sweep: Sweep, *, max_runs: int | None = None, yes: bool = False) -> None:
    """Refuse, before the plan is expanded, more runs than max_runs (default: the sweep file's)
    without `yes`, and more than MAX_PLAN_RUNS in any case."""
    limit = sweep.max_runs if max_runs is None else max_runs
    if sweep.size > MAX_PLAN_RUNS:
        raise ConfigError(f"the sweep has {sweep.size} runs, more than the {MAX_PLAN_RUNS} one sweep can "
                          f"plan; split it into several sweeps")
    if sweep.size > limit and not yes:
        raise ConfigError(f"the sweep has {sweep.size} runs, more than the maximum {limit}; pass --yes to run "
                          f"it anyway, or raise --max-runs / max_runs")


def validate(sweep: Sweep, runs: list[Run], *, max_runs: int | None = None, yes: bool = False) -> None:
    """The size (check_size), then every run's configuration is built once (nothing is simulated);
    the first bad one is named."""
    check_size(sweep, max_runs=max_runs, yes=yes)
    for run in runs:
        try:
            prepare(sweep.base, run.values)
        except ConfigError as exc:
            raise ConfigError(f"run {run.index} ({run.values}): {exc}") from None


def run_sweep(sweep: Sweep, out: Path, executor, *, title: str = "sweep", progress: Progress | None = None,
              max_runs: int | None = None, yes: bool = False, validated: bool = False,
              style: FigureStyle = FigureStyle()) -> SweepOutcome:
    """Run the sweep into `out` (validated first unless the caller already did: `validated`); figures
    in `style`."""
    if not validated:
        check_size(sweep, max_runs=max_runs, yes=yes)
    runs = sweep.runs()
    if not validated:
        validate(sweep, runs, max_runs=max_runs, yes=yes)
    with FolderLock(out):
        store = SweepStore(out, sweep)
        earlier = {row["run"]: row for row in store.rows()}      # the last record of a run wins
        todo = [run for run in runs if run.index not in earlier]
        failed = sum(1 for row in earlier.values() if row.get("error"))
        ran = 0
        interrupted = False
        try:
            for row in executor.results(run_one, sweep.base, todo):
                store.append(row)
                ran += 1
                failed += bool(row.get("error"))
                if progress is not None:
                    progress(row)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            # from the file, not from `ran`: a stop can land after a row is written and before it is counted
            table = store.table()
            if len(table):
                store.write_tables(table)
        report = None
        if not interrupted and len(table):
            report = write_report(table, sweep.axes, out, title, log=log_axes(sweep), style=style,
                                  configuration={"base": sweep.base, "grid": sweep.grid,
                                                 "random_axes": sweep.random_axes, "samples": sweep.samples,
                                                 "random_seed": sweep.random_seed, "runs": len(runs)})
    return SweepOutcome(table, len(runs), ran, failed, interrupted, report)


def sweep(spec: Sweep | dict[str, Any] | str | Path, client: Any = None, *, out: str | Path | None = None,
          workers: int | None = None, progress: Progress | None = None, max_runs: int | None = None,
          yes: bool = False, style: FigureStyle = FigureStyle(), title: str = "sweep",
          starting: Callable[[str], None] | None = None) -> SweepOutcome:
    """Run a sweep from Python (`nnsmc.sweep`, and `nnsmc sweep`): every run validated first, then run,
    written row by row, tables, figures and a report (docs/SWEEPS.md).

    Parameters
    ----------
    spec : Sweep, dict or str or Path
        A Sweep, a dict laid out as a sweep file, or a sweep file's (TOML) path.
    client : distributed.Client or str, optional
        The caller's Dask client (left open) or a scheduler's address; default a local pool.
    out : str or Path, optional
        The output folder; default results/sweep-PLANHASH. Rerunning into it completes the sweep.
    workers : int, optional
        Processes of the local pool (without client), 1 to 4 per core; default one per core.
    progress : callable, optional
        Called with each finished run's row (a dict) as it arrives.
    max_runs : int, optional
        The largest plan run without `yes`; default the sweep file's max_runs.
    yes : bool, default False
        Run a plan larger than max_runs.
    style : FigureStyle, default FigureStyle()
        How the figures are written (format, dpi).
    title : str, default "sweep"
        The report's title.
    starting : callable, optional
        Told the executor's description (a str) once the output folder is taken (locked, not another
        plan's), before the first run.

    Returns
    -------
    SweepOutcome
        The outcome: `table` (a pandas DataFrame, one row per run), `planned`, `ran` (by this call),
        `failed` (rows with an error), `interrupted` (Ctrl-C), `report` (the report's path, or None).

    Raises
    ------
    ConfigError
        If the spec or one of its runs is invalid (the first bad run named), the plan is too large,
        the workers out of range, or the output folder is locked or holds another plan.
    """
    if isinstance(spec, (str, Path)):
        spec = Sweep.from_toml(Path(spec))
    elif isinstance(spec, dict):
        spec = Sweep.from_dict(spec)
    check_size(spec, max_runs=max_runs, yes=yes)
    out = Path(out) if out is not None else Path("results") / f"sweep-{spec.fingerprint()}"
    runs = spec.runs()
    validate(spec, runs, max_runs=max_runs, yes=yes)
    executor = DaskCluster(client) if client is not None else LocalPool(workers)
    try:
        with FolderLock(out):
            SweepStore(out, spec)      # a folder of another plan is refused before `starting` is told
            if starting is not None:
                starting(executor.description)
            return run_sweep(spec, out, executor, title=title, progress=progress, validated=True, style=style)
    finally:
        executor.close()
