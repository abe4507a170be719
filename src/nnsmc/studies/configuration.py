"""The configuration of an experiment: its schema (the tables of an experiment file), ExperimentConfig,
the builders of its robot, plant and sensor, and Prepared, an experiment validated and built, ready to run.

An experiment is a pure function of its configuration and seed; running several and writing their
outputs is running.py's, their Markdown summaries summaries.py's. This module loads no figures, so a
process that only needs the builders (realtime/controller_process.py) stays light.
"""

from __future__ import annotations

import functools
import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._validation import finite_float, integer, positive_float, read_toml, reject_unknown
from ..analysis.result import Result
from ..controllers import controller_names, controller_options, make_controller
from ..errors import ConfigError
from ..model.random_arms import GENERATORS, MAX_JOINTS, MIN_JOINTS, random_arm
from ..model.robot import Robot
from ..model.robots import DEFAULT_ROBOT, load_robot, robot_names
from ..schema import check_table, option_types
from ..sim.mismatch import ARMATURE, MISMATCH, true_robot
from ..sim.plant import Plant
from ..sim.plants import make_plant, plant_options
from ..sim.scenarios import scenario, scenario_table_types, with_payload_scale
from ..sim.sensors import SensorConfig
from ..sim.simulation import require_memory_for, simulate

TOP_KEYS: dict[str, Any] = {"controller": str, "seed": int}


def _named(data: dict[str, Any], table: str, default: str) -> str:
    """The `name` key of a table (a string), or the default."""
    name = data.get(table, {}).get("name", default)
    if not isinstance(name, str):
        raise ConfigError(f"name in [{table}] must be a string, got {name!r}")
    return name


def plant_table_options(name: str) -> dict[str, Any]:
    """{key: type} of a [plant] table naming the registered plant `name`: the plant's own options and
    the mismatch every plant takes (applied to its true arm, true_robot)."""
    return {**plant_options(name), **dict.fromkeys((*MISMATCH, ARMATURE), float)}


# The tables of an experiment file: each maps the file's data to the {key: type} of that table
# (schema.py); a new table, or a new key of one, is declared here or where its type lives.
TABLES: dict[str, Callable[[dict[str, Any]], dict[str, Any]]] = {
    "robot": lambda data: {"name": str, "file": str, "tip": str, "freeze": dict[str, float],
                           "generator": str, "seed": int, "n_joints": int},
    "controller_options": lambda data: option_types(controller_options(data["controller"])),
    "scenario": lambda data: scenario_table_types(_named(data, "scenario", "paper")),
    "plant": lambda data: {"name": str, **plant_table_options(_named(data, "plant", "analytic"))},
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


def demo_config(duration_s: float | None = None) -> ExperimentConfig:
    """The foundation's demo: PD with gravity compensation on the `ptp` scenario."""
    return ExperimentConfig("pd", scenario={"name": "ptp"} if duration_s is None
                            else {"name": "ptp", "duration_s": duration_s})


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
    reject_unknown("option", options, plant_table_options(name), f" for plant {name!r}")
    for key in (*MISMATCH, ARMATURE):
        options.pop(key, None)
    return make_plant(name, robot, sample_time_s, **options)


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
