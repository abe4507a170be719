"""The anchors' report read: its tables, its ratios (each so that above 1 is worse for nnsmc), those worse
by more than 10 % than a baseline's, and the baseline file itself (a report of benchmarks/anchors.py, or
a `nnsmc bench --anchors --out` file holding one under "anchors"), refused unless it holds ratios."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from ...errors import ConfigError
from .loop import FINE_SUBSTEPS

WORSE_BY = 0.10


def _table(header: str, rows: list[str]) -> list[str]:
    return [header, "|" + "---|" * header.count(" | ") + "---|", *rows, ""]


def markdown(report: dict) -> str:
    """The tables of the sections the report holds."""
    lines: list[str] = []
    if "calls" in report:
        before = report.get("against")
        rows = [f"| {r['arm']} | {r['call']} | {r['nnsmc_us']:.2f} | {r['anchor_us']:.2f} | {r['ratio']:.1f}x | "
                f"{r['max_difference']:.1e} |" + (f" {r['before_us']:.2f} | {r['before_ratio']:.1f}x | "
                                                 f"{'yes' if r['same_as_before'] else 'no'} |" if before else "")
                for r in report["calls"]]
        lines += _table("| arm | call (nnsmc / Pinocchio) | nnsmc [µs] | Pinocchio [µs] | ratio | largest difference |"
                        + (f" {before} [µs] | {before} ratio | same result |" if before else ""), rows)
    if "closed_loop" in report:
        rows = []
        for r in report["closed_loop"]:
            f = r["realtime_factor"]
            rows.append(f"| {r['arm']} | {f['nnsmc']:.0f} | {f['mujoco_loop']:.0f} | {f['rollout']:.0f} | "
                        f"{r['nnsmc_over_mujoco_loop']:.2f}x | {r['nnsmc_over_rollout']:.2f}x |")
        lines += _table("| arm | nnsmc CNNSMC, compiled loop [x real time] | Python loop over mj_step, PD [x] | "
                        "mujoco.rollout, open loop [x] | nnsmc / mj_step loop | nnsmc / rollout |", rows)
    if "accuracy" in report:
        keys = ("one_sample", "reference_itself", "run", "mujoco_implicitfast")
        rows = [f"| {r['arm']} | " + " | ".join(f"{r[k]['max_q_error_rad']:.1e}, {r[k]['max_tip_error_mm']:.1e}"
                                                for k in keys) + " |" for r in report["accuracy"]]
        lines += _table(f"| arm | nnsmc plant (RK4, 1 ms) against RK4 at 1/{FINE_SUBSTEPS // 2} of its step, one "
                        "sample: q [rad], tip [mm] | that reference against one twice finer | the whole `paper` run, "
                        "closed loop | MuJoCo implicitfast 1 ms against its RK4 at 50 µs, one sample |", rows)
    if "torch" in report:
        rows = [f"| {r['arm']} | {r['controller']} | {r['nnsmc_us']:.2f} | {r['torch_us']:.1f} | "
                f"{r['torch_over_nnsmc']:.0f}x | {r['max_torque_difference_Nm']:.1e} ({r['max_torque_Nm']:.0f}) |"
                for r in report["torch"]]
        lines += _table("| arm | controller | nnsmc step [µs] | PyTorch step [µs] | PyTorch / nnsmc | largest torque "
                        "difference [N m] (of a largest torque) |", rows)
    if "gym" in report:
        rows = [f"| {r['env']} | {r['step_us']:.1f} | {r['dt_s']:g} | {r['realtime_factor']:.0f} | "
                f"{r['step_over_nnsmc']:.2f}x |" for r in report["gym"]["envs"]]
        lines += _table("| environment | step [µs] | simulated time a step [s] | x real time | step / nnsmc's |", rows)
    return "\n".join(lines).rstrip("\n")


def ratios(report: dict) -> dict[str, float]:
    """Every ratio of a report by a name, each read so that above 1 is worse for nnsmc."""
    out = {f"{r['arm']} {r['call']}": r["ratio"] for r in report.get("calls", [])}
    out |= {f"{r['arm']} closed loop / mj_step loop": 1 / r["nnsmc_over_mujoco_loop"]
            for r in report.get("closed_loop", [])}
    out |= {f"{r['arm']} {r['controller']} step / PyTorch's": 1 / r["torch_over_nnsmc"]
            for r in report.get("torch", [])}
    if report.get("gym"):
        out |= {f"gym step / {r['env']}'s": 1 / r["step_over_nnsmc"] for r in report["gym"]["envs"][1:]}
    return out


def worse(report: dict, baseline: dict, by: float = WORSE_BY) -> list[str]:
    """The ratios of `report` worse than the same ratio of `baseline` by more than `by`."""
    before = ratios(baseline)
    return [f"{name}: {now:.3g} against {before[name]:.3g} before ({now / before[name] - 1:+.0%})"
            for name, now in ratios(report).items() if name in before and now > (1 + by) * before[name]]


def against_baseline(report: dict, baseline: dict, name: str) -> dict[str, Any]:
    """The comparison of `report` with `baseline` (read from the file `name`), as plain data: the file, the
    baseline's date, and worse(report, baseline)."""
    return {"file": name, "date": baseline.get("date", "no baseline"), "worse": worse(report, baseline)}


def comparison(against: dict) -> str:
    """The lines of against_baseline(...): each ratio worse by more than 10 % than in the baseline, or none."""
    return "\n".join([f"Worse than {against['file']} ({against['date']}) by more than {WORSE_BY * 100:.0f} %:",
                      *(f"- {line}" for line in against["worse"] or ["none"])])


def read_baseline(path: Path) -> dict[str, Any]:
    """The anchors' report in the JSON file `path` (its "anchors" if it is a `nnsmc bench --out` file);
    ConfigError, in one line, unless it can be read and holds positive ratios."""
    try:
        data = json.loads(path.read_text())
    except OSError as exc:
        raise ConfigError(f"cannot read --baseline {path}: {exc.strerror}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"--baseline {path} is not JSON: {exc}") from None
    report = data.get("anchors", data) if isinstance(data, dict) else data
    hint = "give an `nnsmc bench --anchors --out` file or benchmarks/anchors.json"
    if not isinstance(report, dict):
        raise ConfigError(f"--baseline {path} holds a JSON {type(report).__name__}, not a report of the anchors: "
                          f"{hint}")
    try:
        found = ratios(report)
    except (AttributeError, KeyError, TypeError, ZeroDivisionError) as exc:     # a row without a field, or not a row
        raise ConfigError(f"--baseline {path} is not a report of the anchors ({type(exc).__name__} {exc}): "
                          f"{hint}") from None
    if not found:
        raise ConfigError(f"--baseline {path} holds no ratio of the anchors: {hint}")
    if bad := [name for name, value in found.items() if isinstance(value, bool) or not isinstance(value, float | int)
               or not math.isfinite(value) or value <= 0]:
        raise ConfigError(f"--baseline {path}: not a positive number, the ratio {bad[0]!r}")
    return report
