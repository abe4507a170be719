"""Running experiments and writing them out: `run_experiments` runs several (one per controller),
keeps going when one diverges, and writes into one folder summary.json, summary.md (summaries.py),
figures, a report page and each run's result file; `run_comparison` does so per comparison scenario.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .._atomic import write_file
from .._jit import CACHE_DIR, mark_compiled, not_compiled
from ..analysis import metrics
from ..analysis.paper import paper_distance
from ..analysis.plotting import FigureQueue, FigureStyle, plot_joints, plot_tip_error, plot_tip_error_multiples
from ..analysis.report_page import write_report_page
from ..analysis.result import Result
from ..errors import ConfigError
from ..model.robots import DEFAULT_ROBOT, is_paper_arm
from .configuration import ExperimentConfig, Prepared, robot_table
from .outputs import claim_folder
from .summaries import compare_markdown, is_paper_experiment, payload_line, summary_markdown


def step_timing(controller, result: Result, calls: int = 2000) -> dict[str, float]:
    """Median and 99th percentile wall time of controller.step called from Python as the loop calls
    it, replaying the run's first `calls` recorded samples from the controller's initial state."""
    from .bench import percentiles_us, time_steps

    n = min(calls, len(result.t))
    inputs = (result.q_meas[:n], result.qd_meas[:n], result.q_ref[:n], result.qd_ref[:n], result.qdd_ref[:n])
    controller.reset()
    return percentiles_us(time_steps(controller.step, inputs, n))


def json_safe(value: Any) -> Any:
    """Replace NaN and infinities by None so the output is strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def write_json(path: Path, data: Any) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_file(path, json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n")


def run_experiments(configs: Sequence[ExperimentConfig], out: Path, *,
                    progress: Callable[[str, int, int], None] | None = None,
                    notify: Callable[[str], None] | None = None,
                    figures_progress: Callable[[int, int], None] | None = None,
                    style: FigureStyle = FigureStyle(), force: bool = False) -> dict[str, Any]:
    """Run each configuration (validated all first), write every output into `out` (new or empty;
    `force`: an earlier output there is replaced, outputs.claim_folder), return the summary.
    progress(name, k, n) gets the controller's name; notify(line) is told before a run that compiles
    kernels no run has compiled into the cache yet; figures are written in `style`, and
    figures_progress(written, queued) is told as each is written."""
    prepared = [Prepared(c) for c in configs]
    names = [p.config.controller for p in prepared]
    if len(set(names)) != len(names):
        raise ConfigError(f"each controller may appear once, got {names}")
    claim_folder(out, force=force)
    results: dict[str, Result] = {}
    summary: dict[str, Any] = {"scenario": prepared[0].scenario.name,
                               "robot": prepared[0].robot.name,
                               "plant": prepared[0].config.plant.get("name", "analytic"),
                               "phases": [vars(p) for p in prepared[0].scenario.phases],
                               "paper_experiment": (is_paper_experiment(prepared[0].config.scenario)
                                                    and is_paper_arm(prepared[0].robot)),
                               "payload": payload_line(prepared[0].scenario),
                               "controllers": {}}
    with FigureQueue(style, on_written=figures_progress) as figures:
        for prep in prepared:
            name = prep.config.controller
            callback = None if progress is None else (lambda k, n, _name=name: progress(_name, k, n))
            if notify is not None and not_compiled({prep.kernels}):
                notify(f"compiling the numerical kernels of {prep.kernels} (once for this version of "
                       f"nnsmc: up to a few minutes on a slow machine; cached in {CACHE_DIR})")
            result = prep.run(callback)
            result.save(out / f"{name}.npz")
            results[name] = result
            entry = metrics.summary(result, prep.robot.torque_limits_Nm)
            if summary["paper_experiment"]:
                entry["paper_distance"] = paper_distance(name, entry)
            timing = step_timing(prep.controller, result)
            entry["step_time_us"] = timing["median_us"]
            entry["step_time_p99_us"] = timing["p99_us"]
            mark_compiled({prep.kernels})
            entry["config"] = {"seed": prep.config.seed, "robot": prep.config.robot,
                               "controller": prep.controller.describe(),
                               "scenario": prep.config.scenario, "plant": prep.config.plant,
                               "sensor": vars(prep.sensor)}
            summary["controllers"][name] = entry
            write_json(out / "summary.json", summary)   # after every run: nothing finished is lost
            figures.write(out, f"{name}_tip_error", plot_tip_error, result)
            figures.write(out, f"{name}_joints", plot_joints, result, torque_limits_Nm=prep.robot.torque_limits_Nm)
        write_file(out / "summary.md", summary_markdown(summary))
        if len(results) > 1:
            figures.write(out, "all_tip_error", plot_tip_error_multiples, results)
    write_report_page(out, title=f"nnsmc: scenario {summary['scenario']}, plant {summary['plant']}",
                      reports=[out / "summary.md"], figures=figures.written[-1:] + figures.written[:-1],
                      configuration={n: e["config"] for n, e in summary["controllers"].items()})
    return summary


COMPARE_SCENARIOS = ("paper", "circle")


def run_comparison(controllers: Sequence[str], out: Path, *, plant: dict[str, Any], seed: int = 0,
                   robot: str | dict[str, Any] = DEFAULT_ROBOT, scenarios: dict[str, dict[str, Any]] | None = None,
                   progress: Callable[[str, int, int], None] | None = None,
                   notify: Callable[[str], None] | None = None,
                   figures_progress: Callable[[int, int], None] | None = None,
                   style: FigureStyle = FigureStyle(), force: bool = False) -> dict[str, Any]:
    """Each controller (its default preset) through each comparison scenario; each scenario's outputs
    in out/SCENARIO/ as for reproduce, and out/compare.md (`out` new or empty, or `force`); `scenarios`
    gives a scenario's [scenario] table where it is not the default one. progress(label, k, n) gets
    "SCENARIO/CONTROLLER": a run is named by both (a controller runs once per scenario); notify and
    figures_progress (counted over all scenarios) as for run_experiments."""
    summaries = {}
    figures_before = 0      # figures written for the scenarios run so far
    tables = {scen: (scenarios or {}).get(scen, {"name": scen}) for scen in COMPARE_SCENARIOS}
    configs_by_scenario = {scen: [ExperimentConfig(n, seed=seed, robot=robot_table(robot), scenario=tables[scen],
                                                   plant=plant)
                                  for n in controllers]
                           for scen in COMPARE_SCENARIOS}
    for configs in configs_by_scenario.values():     # validate everything before the first run
        for c in configs:
            Prepared(c)
    claim_folder(out, force=force)
    for scen, configs in configs_by_scenario.items():
        label = None if progress is None else (lambda name, k, n, _scen=scen: progress(f"{_scen}/{name}", k, n))
        counted = None if figures_progress is None else (
            lambda written, queued, _before=figures_before: figures_progress(_before + written, _before + queued))
        summaries[scen] = run_experiments(configs, out / scen, progress=label, notify=notify,
                                          figures_progress=counted, style=style)
        figures_before += len(list((out / scen).glob(f"*.{style.format}")))
    write_file(out / "compare.md", compare_markdown(summaries, plant))
    write_report_page(out, title=f"nnsmc: controller comparison, plant {plant.get('name', 'analytic')}",
                      reports=[out / "compare.md", *(out / scen / "summary.md" for scen in summaries)],
                      figures=[path for scen in summaries
                               for path in sorted((out / scen).glob(f"*tip_error.{style.format}"))],
                      configuration={"controllers": list(controllers), "seed": seed, "robot": robot, "plant": plant,
                                     "scenarios": list(summaries)})
    return summaries
