"""The Markdown summaries of experiments, pure functions of the summaries running.py writes: one
experiment's table (beside the paper's reported values for the paper's own experiment), the demo's
line, and the comparison of controllers over scenarios with the winner of each metric."""

from __future__ import annotations

from typing import Any

from ..analysis.paper import PAPER_REPORTED
from ..sim.scenarios import scenario


def _fmt(value: Any, digits: int = 3) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, list):
        return ", ".join(_fmt(v, digits) for v in value) if value else "-"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def is_paper_experiment(scenario_spec: dict[str, Any]) -> bool:
    """True when the scenario is the paper's experiment as the paper ran it (scenario `paper` with
    its defaults: PTP, then four load changes 5 s apart, 25 s), the only one its numbers describe."""
    options = dict(scenario_spec)
    return options.pop("name", None) == "paper" and scenario("paper", **options) == scenario("paper")


def payload_line(scen) -> str:
    """The scenario's payloads and the rule that sized them, in words ("" for a scenario without one)."""
    masses = sorted(({c.payload.mass_kg for c in scen.payload_changes} | {scen.initial_payload.mass_kg}) - {0.0})
    if not masses:
        return ""
    rule = f", sized by this rule: {scen.payload_rule}" if scen.payload_rule else ""
    return f"tip payload {', '.join(f'{m:.3g}' for m in masses)} kg{rule}"


def _phases_line(phases: list[dict[str, Any]]) -> str:
    return ", ".join(f"{p['label']} {p['start_s']:g}-{p['end_s']:g} s" for p in phases)


def summary_markdown(summary: dict[str, Any]) -> str:
    """The summary as a Markdown table; for the paper's experiment (is_paper_experiment) each measured
    value beside the paper's reported one, for any other scenario or shortened run the measured values
    alone, with the phases that were measured."""
    rows = [("PTP peak tip error [mm]", "ptp_peak_error_mm", "ptp_peak"),
            ("PTP settling time [s]", "ptp_settling_time_s", "ptp_settle"),
            ("load-change peak error [mm]", "load_peak_error_mm", "load_peak"),
            ("load-change settling time [s]", "load_settling_time_s", "load_settle"),
            ("steady-state error [mm]", "steady_state_error_mm", "steady"),
            ("controller step [us]", "step_time_us", "step")]
    with_paper = summary.get("paper_experiment", False)
    phases = summary.get("phases", [])
    lines = [f"# Results: scenario `{summary['scenario']}`, robot `{summary['robot']}`, plant `{summary['plant']}`",
             ""]
    if with_paper:
        lines.append("Measured here / reported by the paper (Section 2.2).")
    elif summary["scenario"] == "paper":
        lines.append("Measured here only: this is not the paper's experiment as the paper ran it (PTP, then four "
                     "load changes 5 s apart, 25 s), so its reported numbers are left out.")
    else:
        lines.append(f"Measured here (the paper reports numbers for its own experiment only, not for "
                     f"`{summary['scenario']}`).")
    if summary.get("payload"):
        lines.append(f"The {summary['payload']}.")
    lines += [f"Phases measured: {_phases_line(phases)}; the steady-state error is the largest, over these "
              f"phases, of the mean tip error in each phase's last 0.5 s." if phases else "",
              "Settling: the tip error stays within 0.1 mm for the rest of the phase (docs/METRICS.md).", ""]
    names = list(summary["controllers"])
    lines.append("| metric | " + " | ".join(n.upper() for n in names) + " |")
    lines.append("|---|" + "---|" * len(names))
    for label, key, paper_key in rows:
        cells = []
        for n in names:
            value = summary["controllers"][n].get(key)
            measured = "not settled" if value is None and "settling" in key else _fmt(value)
            if isinstance(value, list) and "settling" in key:
                measured = ", ".join("not settled" if v is None else _fmt(v) for v in value)
            reported = PAPER_REPORTED.get(n, {}).get(paper_key, "-")
            cells.append(f"{measured} / {reported}" if with_paper else measured)
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    if with_paper and any("paper_distance" in summary["controllers"][n] for n in names):
        lines.append("| distance to the paper's figures [decades] | " + " | ".join(
            _fmt(summary["controllers"][n].get("paper_distance"), 2) + " / 0" for n in names) + " |")
    lines.append("| max torque [N m] | " + " | ".join(
        _fmt(summary["controllers"][n]["max_abs_torque_Nm"]) for n in names) + " |")
    lines.append("| saturation time [s] | " + " | ".join(
        _fmt(summary["controllers"][n]["saturation_time_s"]) for n in names) + " |")
    lines.append("| gains | " + " | ".join(summary["controllers"][n]["config"]["controller"].get("gains", "-")
                                          for n in names) + " |")
    lines.append("| status | " + " | ".join(_outcome(summary["controllers"][n]) for n in names) + " |")
    return "\n".join(lines) + "\n"


def _outcome(entry: dict[str, Any]) -> str:
    """A run's outcome for the summary: completed, missed aim (which phases, the aim) or diverged (why)."""
    if entry["diverged"]:
        return "diverged: " + entry["message"]
    if entry.get("missed_aim_phases"):
        return f"missed aim: {', '.join(entry['missed_aim_phases'])} rest above {entry['aim_mm']:g} mm"
    return "completed"


def demo_report(summary: dict[str, Any]) -> str:
    """The demo's one-line report from its summary."""
    s = summary["controllers"]["pd"]
    return (f"pd on ptp: status {_outcome(s)}; PTP peak tip error {_fmt(s['ptp_peak_error_mm'])} mm; "
            f"load-step peak {_fmt(s['load_peak_error_mm'])} mm; "
            f"steady-state error {_fmt(s['steady_state_error_mm'])} mm")


COMPARED_METRICS: tuple[tuple[str, str], ...] = (
    ("PTP / tracking peak error [mm]", "ptp_peak_error_mm"),
    ("largest load-change peak [mm]", "max_load_peak_error_mm"),
    ("mean load-change settling [s]", "mean_load_settling_time_s"),
    ("steady-state error [mm]", "steady_state_error_mm"),
    ("RMS tip error [mm]", "rms_error_mm"),
    ("torque RMS, sum of joints [N m]", "sum_torque_rms_Nm"),
    ("chattering, sum of joints [N m/s]", "sum_torque_variation_Nm_per_s"),
    ("controller step [us]", "step_time_us"),
)


def _compared_values(entry: dict[str, Any]) -> dict[str, float | None]:
    """The scalar of each compared metric (None when it does not apply or did not settle)."""
    loads = entry["load_peak_error_mm"]
    settles = entry["load_settling_time_s"]
    return {
        "ptp_peak_error_mm": entry["ptp_peak_error_mm"],
        "max_load_peak_error_mm": max(loads) if loads and None not in loads else None,
        "mean_load_settling_time_s": (sum(settles) / len(settles)) if settles and None not in settles else None,
        "steady_state_error_mm": entry["steady_state_error_mm"],
        "rms_error_mm": entry["rms_error_mm"],
        "sum_torque_rms_Nm": sum(entry["torque_rms_Nm"]),
        "sum_torque_variation_Nm_per_s": sum(entry["torque_variation_Nm_per_s"]),
        "step_time_us": entry["step_time_us"],
    }


def compare_markdown(summaries: dict[str, dict[str, Any]], plant: dict[str, Any]) -> str:
    """One report: per scenario the metrics table and, per metric, which controller wins (the lowest
    value among the runs that did not diverge)."""
    lines = [f"# Controller comparison, plant `{plant.get('name', 'analytic')}`", ""]
    mismatch = {k: v for k, v in plant.items() if k.endswith("_scale")}
    lines += [f"Plant mismatch: {mismatch}." if mismatch else "No plant mismatch.", ""]
    for scen, summary in summaries.items():
        names = list(summary["controllers"])
        values = {n: _compared_values(summary["controllers"][n]) for n in names}
        lines += [f"## Scenario `{scen}`", "", "| metric | " + " | ".join(names) + " |",
                  "|---|" + "---|" * len(names)]
        winners = []
        for label, key in COMPARED_METRICS:
            cells = [_fmt(values[n][key]) if not summary["controllers"][n]["diverged"] else "diverged"
                     for n in names]
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
            ranked = [(values[n][key], n) for n in names
                      if values[n][key] is not None and not summary["controllers"][n]["diverged"]]
            if ranked:
                winners.append(f"- {label}: **{min(ranked)[1]}**")
        lines.append("| status | " + " | ".join(_outcome(summary["controllers"][n]) for n in names) + " |")
        diverged = [n for n in names if summary["controllers"][n]["diverged"]]
        lines += ["", "Lowest value per metric:", "", *winners]
        if diverged:
            lines.append(f"- diverged: {', '.join(diverged)}")
        lines.append("")
    return "\n".join(lines)
