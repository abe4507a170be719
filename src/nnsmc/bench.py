"""Benchmarks, measured in one process and one run (docs/PERFORMANCE.md).

- controller step: median and 99th percentile wall time of `ctrl.step` called from Python as the
  loop calls it, on inputs recorded from a closed-loop run, for every registered controller; for the
  neural-network controllers also the NumPy reference step on the same inputs, and the ratio;
- scenario: wall time of the whole `paper` scenario per controller and its real-time factor
  (simulated seconds per wall second), with the plant's integrator settings.
"""

from __future__ import annotations

import platform
import time
from typing import Any

import numpy as np

from .controllers import controller_names, make_controller
from .plant import AnalyticPlant
from .robot import default_robot
from .scenarios import scenario
from .simulation import simulate


def percentiles_us(samples_ns: np.ndarray) -> dict[str, float]:
    return {"median_us": float(np.median(samples_ns) / 1e3), "p99_us": float(np.percentile(samples_ns, 99) / 1e3)}


def time_steps(step, inputs: tuple[np.ndarray, ...], repeats: int) -> np.ndarray:
    """Wall time (ns) of each of `repeats` calls step(q, qd, q_ref, qd_ref, qdd_ref), cycling inputs."""
    n = len(inputs[0])
    out = np.empty(repeats, dtype=np.int64)
    clock = time.perf_counter_ns
    for i in range(repeats):
        k = i % n
        args = (inputs[0][k], inputs[1][k], inputs[2][k], inputs[3][k], inputs[4][k])
        t0 = clock()
        step(*args)
        out[i] = clock() - t0
    return out


def run_benchmarks(*, repeats: int = 20000, scenario_name: str = "paper",
                   controllers: list[str] | None = None) -> dict[str, Any]:
    """Every figure of docs/PERFORMANCE.md, as plain data."""
    robot = default_robot()
    names = controllers or controller_names()
    scen = scenario(scenario_name)
    plant = AnalyticPlant(robot)
    report: dict[str, Any] = {
        "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine(),
                    "system": platform.platform()},
        "scenario": {"name": scen.name, "duration_s": scen.duration_s, "sample_time_s": scen.sample_time_s,
                     "integrator": f"RK4, {plant.substeps} substeps per sample"},
        "controllers": {},
    }
    for name in names:
        ctrl = make_controller(name, robot)
        simulate(robot, ctrl, scenario(scenario_name, duration_s=scen.duration_s))  # warm-up, compile
        t0 = time.perf_counter()
        result = simulate(robot, ctrl, scen)
        wall = time.perf_counter() - t0
        inputs = (result.q_meas, result.qd_meas, result.q_ref, result.qd_ref, result.qdd_ref)
        ctrl.reset()
        entry: dict[str, Any] = {
            "step": percentiles_us(time_steps(ctrl.step, inputs, repeats)),
            "scenario_wall_s": wall,
            "real_time_factor": scen.duration_s / wall,
        }
        reference = getattr(ctrl, "reference_step", None)
        if reference is not None:
            ctrl.reset()
            entry["reference_step"] = percentiles_us(time_steps(reference, inputs, max(1000, repeats // 10)))
            entry["reference_to_compiled"] = entry["reference_step"]["median_us"] / entry["step"]["median_us"]
        report["controllers"][name] = entry
    return report


def format_report(report: dict[str, Any]) -> str:
    """The report as a Markdown table."""
    lines = [f"scenario `{report['scenario']['name']}` ({report['scenario']['duration_s']} s, "
             f"{report['scenario']['integrator']}); {report['machine']['processor']}, "
             f"Python {report['machine']['python']}", "",
             "| controller | step median [us] | step p99 [us] | NumPy reference median [us] | ratio | "
             "scenario wall [s] | real-time factor |",
             "|---|---|---|---|---|---|---|"]
    for name, e in report["controllers"].items():
        ref = e.get("reference_step")
        lines.append(f"| {name} | {e['step']['median_us']:.2f} | {e['step']['p99_us']:.2f} | "
                     f"{ref['median_us']:.1f} | {e['reference_to_compiled']:.0f}x | " if ref else
                     f"| {name} | {e['step']['median_us']:.2f} | {e['step']['p99_us']:.2f} | - | - | ")
        lines[-1] += f"{e['scenario_wall_s']:.3f} | {e['real_time_factor']:.0f} |"
    return "\n".join(lines) + "\n"
