"""Experiments: a run described by plain data (a TOML file or defaults), executed and written out.

An experiment is a pure function of its configuration and seed. `run_experiments` runs several
(one per controller), keeps going when one diverges, and writes into one folder:
summary.json, summary.md (beside the paper's reported values), figures, and each run's result file.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import metrics
from .._atomic import write_file
from .._jit import CACHE_DIR, mark_compiled, not_compiled
from .._validation import finite_float, integer, positive_float, read_toml, reject_unknown
from ..controllers import controller_names, controller_options, make_controller
from ..errors import ConfigError
from ..analysis.paper import PAPER_REPORTED, paper_distance
from .outputs import claim_folder
from ..sim.plant import AnalyticPlant, Plant
from ..analysis.plotting import FigureQueue, FigureStyle, plot_joints, plot_tip_error, plot_tip_error_multiples
from ..analysis.report_page import write_report_page
from ..analysis.result import Result
from ..model.dynamics import mass_matrix
from ..model.robot import Robot
from ..model.random_arms import GENERATORS, MAX_JOINTS, MIN_JOINTS, random_arm
from ..model.robots import DEFAULT_ROBOT, is_paper_arm, load_robot, robot_names
from ..sim.scenarios import scenario, scenario_factory, with_payload_scale
from ..schema import check_table, option_types, parameter_types
from ..sim.sensors import SensorConfig
from ..sim.simulation import require_memory_for, simulate

MISMATCH = ("mass_scale", "friction_scale", "payload_scale")
ARMATURE = "armature_ratio"     # unmodelled armature, a share of each joint's own inertia (true_robot)
PLANT_OPTIONS: dict[str, dict[str, Any]] = {
    "analytic": {"substeps": int, **dict.fromkeys((*MISMATCH, ARMATURE), float)},
    "mujoco": {"substeps": int, "coulomb": bool, **dict.fromkeys((*MISMATCH, ARMATURE), float)},
}
PLANTS = tuple(PLANT_OPTIONS)
TOP_KEYS: dict[str, Any] = {"controller": str, "seed": int}


def _named(data: dict[str, Any], table: str, default: str) -> str:
    """The `name` key of a table (a string), or the default."""
    name = data.get(table, {}).get("name", default)
    if not isinstance(name, str):
        raise ConfigError(f"name in [{table}] must be a string, got {name!r}")
    return name


def plant_options(name: str) -> dict[str, Any]:
    """{option: type} of the plant `name`."""
    if name not in PLANTS:
        raise ConfigError(f"unknown plant {name!r}; known: {list(PLANTS)}")
    return PLANT_OPTIONS[name]


# The tables of an experiment file: each maps the file's data to the {key: type} of that table
# (schema.py); a new table, or a new key of one, is declared here or where its type lives.
TABLES: dict[str, Callable[[dict[str, Any]], dict[str, Any]]] = {
    "robot": lambda data: {"name": str, "file": str, "tip": str, "freeze": dict[str, float],
                           "generator": str, "seed": int, "n_joints": int},
    "controller_options": lambda data: option_types(controller_options(data["controller"])),
    "scenario": lambda data: {"name": str, **parameter_types(scenario_factory(_named(data, "scenario", "paper")))},
    "plant": lambda data: {"name": str, **plant_options(_named(data, "plant", "analytic"))},
    "sensor": lambda data: option_types(SensorConfig),
}


@dataclass(frozen=True)
class ExperimentConfig:
    """One run: controller and its options, seed, robot (a built-in name, a file or a generated arm,
    robot_table), scenario (name and options), plant, sensor."""

    controller: str
    seed: int = 0
    robot: dict[str, Any] = field(default_factory=lambda: {"name": DEFAULT_ROBOT})
    controller_options: dict[str, Any] = field(default_factory=dict)
    scenario: dict[str, Any] = field(default_factory=lambda: {"name": "paper"})
    plant: dict[str, Any] = field(default_factory=lambda: {"name": "analytic"})
    sensor: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str = "configuration") -> ExperimentConfig:
        reject_unknown("key", data, [*TOP_KEYS, *TABLES], f" in {source}")
        if "controller" not in data:
            raise ConfigError(f"{source} must name a controller (one of {controller_names()})")
        check_table("", {k: v for k, v in data.items() if k in TOP_KEYS}, TOP_KEYS, source)
        for table, keys in TABLES.items():
            if table in data:
                if not isinstance(data[table], dict):
                    raise ConfigError(f"[{table}] in {source} must be a table, got {data[table]!r}")
                check_table(table, data[table], keys(data), source)
        seed = integer("seed", data.get("seed", 0), low=0)
        scen = dict(data.get("scenario", {"name": "paper"}))
        scen.setdefault("name", "paper")
        plant = dict(data.get("plant", {}))
        plant.setdefault("name", "analytic")
        robot = dict(data.get("robot", {}))
        if "name" in robot and "file" in robot:
            raise ConfigError(f"[robot] in {source} takes a built-in name or a file, not both")
        _check_file_keys(robot, f" in [robot] of {source}")
        _check_generated(robot, source)
        if "file" not in robot and "generator" not in robot:
            robot.setdefault("name", DEFAULT_ROBOT)
        return cls(controller=str(data["controller"]), seed=seed, robot=robot,
                   controller_options=dict(data.get("controller_options", {})),
                   scenario=scen, plant=plant, sensor=dict(data.get("sensor", {})))

    @classmethod
    def from_toml(cls, path: Path) -> ExperimentConfig:
        """The experiment of a TOML file; a relative [robot] file is read from the file's folder."""
        data = read_toml(path, "configuration file")
        return cls.from_dict(robot_file_beside(data, path), source=str(path))


GENERATED_KEYS = ("generator", "seed", "n_joints")
FILE_KEYS = ("tip", "freeze")       # what only a robot file takes


def _check_file_keys(robot: dict[str, Any], where: str) -> None:
    """ConfigError for a tip or freeze in a [robot] table that names no file."""
    if "file" not in robot and set(FILE_KEYS) & set(robot):
        name = robot.get("name", DEFAULT_ROBOT)
        raise ConfigError(f"tip and freeze{where} choose the tip and the held joints of a robot file; {name!r} is "
                          f"a built-in arm (docs/BRING-YOUR-OWN-ARM.md)")


def _check_generated(robot: dict[str, Any], source: str) -> None:
    """A [robot] table of a generated arm: generator, seed and optionally n_joints, nothing else."""
    given = set(GENERATED_KEYS) & set(robot)
    if not given:
        return
    if "generator" not in robot:
        raise ConfigError(f"[robot] {' and '.join(sorted(given))} in {source}: only a generated arm takes "
                          f"{' and '.join(sorted(given))}; give generator = one of {list(GENERATORS)}")
    if robot["generator"] not in GENERATORS:
        raise ConfigError(f"[robot] generator in {source} must be one of {list(GENERATORS)}, got "
                          f"{robot['generator']!r}")
    other = sorted(set(robot) - set(GENERATED_KEYS))
    if other:
        raise ConfigError(f"[robot] generator in {source} takes seed and n_joints, not {', '.join(other)}")
    if "seed" not in robot:
        raise ConfigError(f"[robot] seed in {source}: a generated arm needs its seed (an integer >= 0)")
    try:
        integer("seed", robot["seed"], low=0)
        if "n_joints" in robot:
            integer("n_joints", robot["n_joints"], low=MIN_JOINTS, high=MAX_JOINTS)
    except ConfigError as error:
        raise ConfigError(f"[robot] {error} in {source}") from None


def build_plant(robot: Robot, spec: dict[str, Any], sample_time_s: float) -> Plant:
    """The plant named in spec["name"] on the true robot, with its remaining keys as options."""
    options = dict(spec)
    name = options.pop("name", "analytic")
    reject_unknown("option", options, plant_options(name), f" for plant {name!r}")
    for key in (*MISMATCH, ARMATURE):
        options.pop(key, None)
    if name == "mujoco":
        from ..sim.mujoco_plant import MuJoCoPlant

        return MuJoCoPlant(robot, sample_time_s=sample_time_s, **options)
    return AnalyticPlant(robot, **options)


def true_robot(nominal: Robot, spec: dict[str, Any]) -> Robot:
    """The plant's arm: the nominal one with the mismatch of the plant spec applied, masses and
    friction scaled and, for armature_ratio r > 0, an armature the nominal model does not know added
    to each joint: r times the joint's own inertia M_jj at q = 0 of the nominal arm without payload
    (a geared drive's rotor; docs/SIMULATION.md)."""
    scaled = nominal.scaled(mass=spec.get("mass_scale", 1.0), friction=spec.get("friction_scale", 1.0))
    ratio = finite_float(ARMATURE, spec.get(ARMATURE, 0.0), low=0.0)
    if ratio == 0.0:
        return scaled
    added = ratio * np.diag(mass_matrix(nominal.with_payload(0.0), np.zeros(nominal.n_joints)))
    return replace(scaled, joints=tuple(replace(j, rotor_inertia_kgm2=j.rotor_inertia_kgm2 + float(a))
                                        for j, a in zip(scaled.joints, added)))


def build_sensor(spec: dict[str, Any]) -> SensorConfig:
    reject_unknown("sensor option", spec, SensorConfig.__dataclass_fields__)
    return SensorConfig(**spec)


def robot_file_beside(experiment: dict[str, Any], path: Path) -> dict[str, Any]:
    """The experiment `experiment` of the file `path` with a relative [robot] file made relative to
    that file's folder (a file names its robot file as it sees it)."""
    robot = experiment.get("robot")
    if not (isinstance(robot, dict) and isinstance(robot.get("file"), str)):
        return experiment
    return {**experiment, "robot": {**robot, "file": str(path.parent / robot["file"])}}


def robot_table(source: str | dict[str, Any], tip: str | None = None,
                freeze: dict[str, float] | None = None) -> dict[str, Any]:
    """The [robot] table of a robot given as a built-in name or as the path of an MJCF/URDF file, with
    a file's `tip` and `freeze` (a table given is returned as it is)."""
    if isinstance(source, dict):
        return source
    table = {"name" if source in robot_names() else "file": source,
             **({"tip": tip} if tip is not None else {}), **({"freeze": dict(freeze)} if freeze else {})}
    _check_file_keys(table, "")
    return table


def build_robot(spec: dict[str, Any]) -> Robot:
    """The nominal arm of an experiment's [robot] table: a built-in `name`, a `file` (MJCF or
    URDF, checked against MuJoCo and Pinocchio when loaded) with an optional `tip` and `freeze`
    ({joint: value} held still, e.g. a gripper's fingers; docs/BRING-YOUR-OWN-ARM.md), or a
    generated arm (`generator = "random"`, `seed`, optional `n_joints`; model/random_arms.py)."""
    if "generator" in spec:
        _check_generated(spec, "the [robot] table")
        return random_arm(spec["seed"], spec.get("n_joints"))
    return load_robot(spec.get("file") or spec.get("name", DEFAULT_ROBOT), tip=spec.get("tip"),
                      freeze=spec.get("freeze"))


def _canonical(table: dict[str, Any]) -> str | None:
    """A table of plain data as a hashable key (a [robot] file's key carries the file's SHA-256, so
    an edited file is loaded and checked again); None for a table holding Python objects."""
    digest = None
    if isinstance(table.get("file"), str):
        try:
            digest = hashlib.sha256(Path(table["file"]).read_bytes()).hexdigest()
        except OSError:
            digest = None                   # load_robot names the missing file
    try:
        return json.dumps([table, digest], sort_keys=True)
    except (TypeError, ValueError):
        return None


def _sized_scenario(robot: Robot, table: dict[str, Any], payload_scale: float):
    """The scenario of a [scenario] table sized for `robot`, its payloads scaled."""
    options = dict(table)
    return with_payload_scale(scenario(options.pop("name"), robot=robot, **options), payload_scale)


# Shared by the experiments of one process that name the same tables (a sweep's runs): arms and
# scenarios are immutable, and building them is most of preparing a run. Sized for a sweep over a
# few hundred arms whose every arm recurs once per controller (examples/study-random-arms.toml).
@functools.lru_cache(maxsize=512)
def _nominal_arm(robot_key: str) -> Robot:
    return build_robot(json.loads(robot_key)[0])


@functools.lru_cache(maxsize=512)
def _plant_arm(robot_key: str, mass_scale: float, friction_scale: float, armature_ratio: float) -> Robot:
    return true_robot(_nominal_arm(robot_key), {"mass_scale": mass_scale, "friction_scale": friction_scale,
                                                ARMATURE: armature_ratio})


@functools.lru_cache(maxsize=1024)
def _scenario(robot_key: str, scenario_key: str, payload_scale: float):
    return _sized_scenario(_nominal_arm(robot_key), json.loads(scenario_key)[0], payload_scale)


@dataclass
class Prepared:
    """A validated experiment, ready to run (everything built before any run starts; the arms and
    the scenario are shared with the experiments of this process that name the same tables)."""

    config: ExperimentConfig

    def __post_init__(self) -> None:
        config = self.config
        scale = {key: positive_float(key, config.plant.get(key, 1.0)) for key in MISMATCH}
        scale[ARMATURE] = finite_float(ARMATURE, config.plant.get(ARMATURE, 0.0), low=0.0)
        robot_key, scenario_key = _canonical(config.robot), _canonical(config.scenario)
        if robot_key is None or scenario_key is None:       # Python objects in a table: built for this one
            self.robot = build_robot(config.robot)
            self.plant_robot = true_robot(self.robot, scale)
            self.scenario = _sized_scenario(self.robot, config.scenario, scale["payload_scale"])
        else:
            self.robot = _nominal_arm(robot_key)
            self.plant_robot = _plant_arm(robot_key, scale["mass_scale"], scale["friction_scale"], scale[ARMATURE])
            self.scenario = _scenario(robot_key, scenario_key, scale["payload_scale"])
        require_memory_for(self.scenario)
        self.controller = make_controller(config.controller, self.robot, seed=config.seed,
                                          sample_time_s=self.scenario.sample_time_s,
                                          **config.controller_options)
        self.sensor = build_sensor(config.sensor)
        build_plant(self.plant_robot, config.plant, self.scenario.sample_time_s)  # validate now

    @property
    def kernels(self) -> str:
        """What this experiment's run compiles (the loop's and the law's kernels are per plant, law and
        joint count), as the first run's notice names it."""
        return f"{self.config.controller} on the {self.config.plant.get('name', 'analytic')} plant, " \
               f"{self.robot.n_joints} joints"

    def run(self, progress: Callable[[int, int], None] | None = None) -> Result:
        plant = build_plant(self.plant_robot.with_payload(self.scenario.initial_payload), self.config.plant,
                            self.scenario.sample_time_s)
        result = simulate(self.plant_robot, self.controller, self.scenario, plant=plant, sensor=self.sensor,
                          seed=self.config.seed, progress=progress)
        result.meta["plant"] = dict(self.config.plant)
        result.meta["robot"] = self.robot.name       # the nominal arm, mismatch aside
        result.meta["robot_source_sha256"] = self.robot.source
        return result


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
                               "payload": _payload_line(prepared[0].scenario),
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


def _payload_line(scen) -> str:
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


def demo_config(duration_s: float | None = None) -> ExperimentConfig:
    """The foundation's demo: PD with gravity compensation on the `ptp` scenario."""
    return ExperimentConfig("pd", scenario={"name": "ptp"} if duration_s is None
                            else {"name": "ptp", "duration_s": duration_s})


def demo_report(summary: dict[str, Any]) -> str:
    """The demo's one-line report from its summary."""
    s = summary["controllers"]["pd"]
    return (f"pd on ptp: status {_outcome(s)}; PTP peak tip error {_fmt(s['ptp_peak_error_mm'])} mm; "
            f"load-step peak {_fmt(s['load_peak_error_mm'])} mm; "
            f"steady-state error {_fmt(s['steady_state_error_mm'])} mm")


COMPARE_SCENARIOS = ("paper", "circle")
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
                      figures=[path for scen in summaries for path in sorted((out / scen).glob(f"*tip_error.{style.format}"))],
                      configuration={"controllers": list(controllers), "seed": seed, "robot": robot, "plant": plant,
                                     "scenarios": list(summaries)})
    return summaries
