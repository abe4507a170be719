"""The output folder of a sweep: nothing finished is lost, and a rerun completes only what is missing.

    plan.json      the sweep's fingerprint and size: a folder belongs to one plan
    rows.jsonl     one JSON line per finished run, appended and flushed to disk as each run finishes
    sweep.parquet  the tidy table, one row per run in plan order (written atomically: a temporary
    sweep.csv      file renamed over the old one, so an interruption never leaves a half table)

A line cut short by a crash is removed when the folder is opened again, so that run is simply run again; a line that is
not a row of the plan (damaged, or for a run the plan does not have) is ignored with a warning.
"""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path
from typing import Any

import pandas as pd

from ..._atomic import naming, replacing, write_file
from ..._extras import require
from ...errors import ConfigError, NnsmcWarning
from .spec import Sweep


class SweepStore:
    def __init__(self, out: Path, sweep: Sweep) -> None:
        require("pyarrow", "sweeps", "a sweep's Parquet table")
        self.out = out
        self.rows_path = out / "rows.jsonl"
        self.planned = sweep.size
        plan = {"fingerprint": sweep.fingerprint(), "runs": self.planned, "axes": sweep.axes}
        plan_path = out / "plan.json"
        if plan_path.exists():
            if _read_plan(plan_path).get("fingerprint") != plan["fingerprint"]:
                raise ConfigError(f"{out} holds the results of another sweep plan; choose another --out")
        else:
            out.mkdir(parents=True, exist_ok=True)
            write_file(plan_path, json.dumps(plan, indent=2) + "\n")
        if self.rows_path.exists():
            _drop_cut_line(self.rows_path)

    def rows(self) -> list[dict[str, Any]]:
        """Every complete row of this plan written so far. A last line cut off by a crash is skipped;
        any other line that is not a row of this plan is ignored with a warning."""
        if not self.rows_path.exists():
            return []
        rows, ignored = [], []
        lines = self.rows_path.read_bytes().split(b"\n")
        for number, line in enumerate(lines, start=1):
            row = _parse_row(line, self.planned)
            if row is not None:
                rows.append(row)
            elif line.strip() and number < len(lines):     # the last piece has no newline: cut off
                ignored.append(number)
        if ignored:
            shown = ", ".join(map(str, ignored[:10])) + (", ..." if len(ignored) > 10 else "")
            warnings.warn(f"{self.rows_path}: ignored {len(ignored)} line(s) that are not rows of this sweep's "
                          f"plan (line {shown}); their runs are run again", NnsmcWarning, stacklevel=2)
        return rows

    def append(self, row: dict[str, Any]) -> None:
        with naming(self.rows_path), self.rows_path.open("ab") as f:
            f.write((json.dumps(row, allow_nan=True) + "\n").encode())
            f.flush()
            os.fsync(f.fileno())

    def table(self) -> pd.DataFrame:
        """The tidy table: one row per finished run (the last record of a run wins), in plan order."""
        rows = {row["run"]: row for row in self.rows()}
        frame = pd.DataFrame([rows[k] for k in sorted(rows)])
        if "error" in frame:
            frame["error"] = frame["error"].fillna("").astype(str)
        for column in frame.columns[frame.dtypes == object]:
            kinds = {type(v) for v in frame[column] if v is not None and not (isinstance(v, float) and v != v)}
            if len(kinds) > 1 and not kinds <= {int, float} and not kinds <= {bool}:
                # an axis mixing types (TOML allows [1.0, "x"]): one column type for Parquet, as text
                frame[column] = frame[column].map(lambda v: None if v is None or v != v else str(v))
        return frame

    def write_tables(self, frame: pd.DataFrame | None = None) -> pd.DataFrame:
        """Write sweep.parquet and sweep.csv atomically from `frame` (default: table()); returns it."""
        frame = self.table() if frame is None else frame
        with replacing(self.out / "sweep.parquet", "wb") as file:
            frame.to_parquet(file, index=False)
        write_file(self.out / "sweep.csv", frame.to_csv(index=False))
        return frame


def _drop_cut_line(path: Path) -> None:
    """Remove a last line cut short by a crash (its run is run again)."""
    data = path.read_bytes()
    whole = data.rfind(b"\n") + 1
    if whole < len(data):
        with path.open("r+b") as f:
            f.truncate(whole)


def _read_plan(path: Path) -> dict[str, Any]:
    """plan.json as written by SweepStore; ConfigError naming the file if it is damaged."""
    try:
        plan = json.loads(path.read_bytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(f"{path} is damaged ({exc}): it is not the plan this tool wrote; remove the folder "
                          f"or choose another --out") from None
    if not isinstance(plan, dict) or not isinstance(plan.get("fingerprint"), str):
        raise ConfigError(f"{path} is damaged (no fingerprint): it is not the plan this tool wrote; remove the "
                          f"folder or choose another --out")
    return plan


def _parse_row(line: bytes, planned: int) -> dict[str, Any] | None:
    """The row on one line of rows.jsonl, or None if the line is not a row of a plan of `planned` runs."""
    try:
        row = json.loads(line.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None
    if not isinstance(row, dict):
        return None
    index = row.get("run")
    if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < planned:
        return None
    return row
