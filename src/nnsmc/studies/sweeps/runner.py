"""One run of a sweep, as a pure function of the base experiment and the run's axis values: the row
of the tidy table (axis values, controller, seed, every metric of the summary schema flattened, the
error if any, the wall time). It never raises: a run that fails is a row with its error."""

from __future__ import annotations

import json
import time
from typing import Any

from ...analysis import metrics
from ...analysis.paper import paper_distance
from ...model.robots import is_paper_arm
from .spec import Run, prepare

# the summary's nested per-phase records are left out: their values are in the flattened lists
NOT_TABULATED = ("phases", "status", "message")


def cell(value: Any) -> Any:
    """A table cell: numbers, strings and booleans as they are, anything else as JSON text."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return json.dumps(value)


def flatten_summary(summary: dict[str, Any]) -> dict[str, Any]:
    """Scalars as they are; a list becomes one column per element, numbered from 1."""
    flat: dict[str, Any] = {}
    for key, value in summary.items():
        if key in NOT_TABULATED:
            continue
        if isinstance(value, list):
            for i, v in enumerate(value, start=1):
                flat[f"{key}_{i}"] = v
        else:
            flat[key] = value
    return flat


def identity_row(base: dict[str, Any], run: Run) -> dict[str, Any]:
    """The columns that say which run a row is: its index, controller, seed and axis values."""
    return {"run": run.index, "controller": base.get("controller"), "seed": base.get("seed", 0),
            **{name: cell(value) for name, value in run.values.items()}}


def summarize(base: dict[str, Any], run: Run) -> dict[str, Any]:
    """Execute one run and return its summary (metrics.summary, with the distance to the paper's
    figures for a run of the `paper` scenario); bad input or a failure raises."""
    prepared = prepare(base, run.values)
    summary = metrics.summary(prepared.run(), prepared.robot.torque_limits_Nm)
    if prepared.scenario.name == "paper" and is_paper_arm(prepared.robot):     # the paper's numbers are its arm's
        summary["paper_distance"] = paper_distance(prepared.config.controller, summary)
    return summary


def run_one(base: dict[str, Any], run: Run) -> dict[str, Any]:
    """Execute one run and return its row."""
    started = time.perf_counter()
    row = identity_row(base, run)
    try:
        summary = summarize(base, run)
        row.update(flatten_summary(summary))
        row["error"] = summary["message"]
    except Exception as exc:  # noqa: BLE001 - a failing run is recorded, the sweep goes on
        row["error"] = f"{type(exc).__name__}: {exc}"
    row["wall_s"] = time.perf_counter() - started
    return row
