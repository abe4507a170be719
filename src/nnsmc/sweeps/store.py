"""The output folder of a sweep: nothing finished is lost, and a rerun completes only what is missing.

    plan.json      the sweep's fingerprint and size: a folder belongs to one plan
    rows.jsonl     one JSON line per finished run, appended and flushed to disk as each run finishes
    sweep.parquet  the tidy table, one row per run in plan order (written atomically: a temporary
    sweep.csv      file renamed over the old one, so an interruption never leaves a half table)

A line cut short by a crash is ignored on reading, so that run is simply run again.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import pandas as pd

from .._extras import require
from ..errors import ConfigError
from .spec import Sweep


class SweepStore:
    def __init__(self, out: Path, sweep: Sweep) -> None:
        require("pyarrow", "sweeps", "a sweep's Parquet table")
        self.out = out
        self.rows_path = out / "rows.jsonl"
        plan = {"fingerprint": sweep.fingerprint(), "runs": len(sweep.runs()), "axes": sweep.axes}
        plan_path = out / "plan.json"
        if plan_path.exists():
            try:
                existing = json.loads(plan_path.read_text())
            except json.JSONDecodeError:
                existing = {}
            if existing.get("fingerprint") != plan["fingerprint"]:
                raise ConfigError(f"{out} holds the results of another sweep plan; choose another --out")
        else:
            out.mkdir(parents=True, exist_ok=True)
            _write_atomic(plan_path, json.dumps(plan, indent=2) + "\n")

    def rows(self) -> list[dict[str, Any]]:
        """Every complete row written so far (a cut-off last line is skipped)."""
        if not self.rows_path.exists():
            return []
        rows = []
        for line in self.rows_path.read_text().splitlines():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                continue
        return rows

    def append(self, row: dict[str, Any]) -> None:
        with self.rows_path.open("a+b") as f:
            f.seek(0, os.SEEK_END)
            if f.tell() > 0:
                f.seek(-1, os.SEEK_END)
                if f.read(1) != b"\n":    # a line cut short by a crash: start on a fresh line
                    f.write(b"\n")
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

    def write_tables(self) -> pd.DataFrame:
        frame = self.table()
        tmp = self.out / ".sweep.parquet.tmp"
        frame.to_parquet(tmp, index=False)
        os.replace(tmp, self.out / "sweep.parquet")
        _write_atomic(self.out / "sweep.csv", frame.to_csv(index=False))
        return frame


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
