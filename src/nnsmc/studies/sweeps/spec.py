"""Sweep files: a base experiment and the axes to vary, expanded into the list of runs (the plan).

    max_runs = 2000              # optional guard (default 2000): a larger plan needs --yes
    [base]                       # one experiment, exactly as a file for `nnsmc run`
    controller = "cnnsmc"
    [base.scenario]
    name = "paper"
    [grid]                       # every combination of these values, in the order written
    controller = ["cnnsmc", "dnnsmc"]
    seed = [0, 1, 2]
    "plant.mass_scale" = [0.7, 1.0, 1.3]
    [random]                     # optional: `samples` random draws, each combined with every grid point
    samples = 20
    seed = 0                     # the draws are a pure function of this seed
    [random.axes]
    "plant.friction_scale" = { uniform = [0.7, 1.3] }

Axis names: `controller`, `seed`, `TABLE.OPTION` for TABLE one of robot (e.g. `robot.seed` of a
generated arm), controller_options, scenario, plant, sensor (the option as in an experiment file), and
`gain_scale.OPTION`: a factor applied to the controller's own value of OPTION (its preset's or the base's),
for sensitivity grids around the defaults.
Random distributions: {uniform = [lo, hi]}, {loguniform = [lo, hi]}, {integers = [lo, hi]} (both
ends included) and {choice = [v1, v2, ...]}.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..._validation import integer, read_toml, reject_unknown
from ...errors import ConfigError
from ...schema import matches
from ..configuration import ExperimentConfig, Prepared, robot_file_beside

TABLES = ("robot", "controller_options", "scenario", "plant", "sensor")
SWEEP_KEYS = ("max_runs", "base", "grid", "random")
RANDOM_KEYS = ("samples", "seed", "axes")
DISTRIBUTIONS = ("uniform", "loguniform", "integers", "choice")
DEFAULT_MAX_RUNS = 2000


def check_axis_name(name: str) -> None:
    """Raise ConfigError unless `name` is a sweep axis (module docstring)."""
    if name in ("controller", "seed"):
        return
    table, _, option = name.partition(".")
    if table in (*TABLES, "gain_scale") and option:
        return
    raise ConfigError(f"unknown axis {name!r}: use controller, seed, gain_scale.OPTION or TABLE.OPTION "
                      f"with TABLE one of {list(TABLES)}")


def _check_distribution(name: str, spec: Any) -> None:
    if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in DISTRIBUTIONS:
        raise ConfigError(f"random axis {name!r} must be one of {{uniform = [lo, hi]}}, {{loguniform = [lo, hi]}}, "
                          f"{{integers = [lo, hi]}}, {{choice = [...]}}; got {spec!r}")
    kind, args = next(iter(spec.items()))
    if not isinstance(args, list) or not args:
        raise ConfigError(f"random axis {name!r}: {kind} needs a non-empty list, got {args!r}")
    if kind == "choice":
        return
    if len(args) != 2 or not all(matches(v, float) for v in args) or args[0] > args[1]:
        raise ConfigError(f"random axis {name!r}: {kind} needs [lo, hi] with finite lo <= hi, got {args!r}")
    if kind == "loguniform" and args[0] <= 0:
        raise ConfigError(f"random axis {name!r}: loguniform needs lo > 0, got {args!r}")
    if kind == "integers" and not all(matches(v, int) for v in args):
        raise ConfigError(f"random axis {name!r}: integers needs 64-bit integer bounds, got {args!r}")


def _draw(rng: np.random.Generator, spec: dict) -> Any:
    kind, args = next(iter(spec.items()))
    if kind == "uniform":
        return float(rng.uniform(args[0], args[1]))
    if kind == "loguniform":
        return float(math.exp(rng.uniform(math.log(args[0]), math.log(args[1]))))
    if kind == "integers":
        return int(rng.integers(args[0], args[1], endpoint=True))
    return args[int(rng.integers(len(args)))]


@dataclass(frozen=True)
class Run:
    """One run of a sweep: its place in the plan and the value of every axis."""

    index: int
    values: dict[str, Any]


@dataclass(frozen=True)
class Sweep:
    """A parsed, checked sweep file (module docstring); `runs()` is the plan."""

    base: dict[str, Any]
    grid: dict[str, list] = field(default_factory=dict)
    random_axes: dict[str, dict] = field(default_factory=dict)
    samples: int = 0
    random_seed: int = 0
    max_runs: int = DEFAULT_MAX_RUNS

    @classmethod
    def from_toml(cls, path: Path) -> Sweep:
        data = read_toml(path, "sweep file")
        if isinstance(data.get("base"), dict):
            data["base"] = robot_file_beside(data["base"], path)
        return cls.from_dict(data, source=str(path))

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str = "sweep") -> Sweep:
        reject_unknown("key", data, SWEEP_KEYS, f" in {source}")
        if not isinstance(data.get("base"), dict):
            raise ConfigError(f"{source} needs a [base] table: the experiment the axes vary")
        ExperimentConfig.from_dict(data["base"], source=f"[base] of {source}")
        grid = data.get("grid", {})
        if not isinstance(grid, dict):
            raise ConfigError(f"[grid] in {source} must be a table of axis = [values]")
        for name, values in grid.items():
            check_axis_name(name)
            if not isinstance(values, list):
                raise ConfigError(f"grid axis {name!r} must be a list of values, got {values!r}")
            if not values:
                raise ConfigError(f"grid axis {name!r} is empty")
        random = data.get("random", {})
        if not isinstance(random, dict):
            raise ConfigError(f"[random] in {source} must be a table")
        reject_unknown("key", random, RANDOM_KEYS, " in [random]")
        samples = integer("[random] samples", random.get("samples", 0), low=0)
        seed = integer("[random] seed", random.get("seed", 0), low=0)
        axes = random.get("axes", {})
        if not isinstance(axes, dict):
            raise ConfigError("[random.axes] must be a table of axis = {distribution = [...]}")
        for name, spec in axes.items():
            check_axis_name(name)
            if name in grid:
                raise ConfigError(f"axis {name!r} is both a grid and a random axis")
            _check_distribution(name, spec)
        if axes and samples == 0:
            raise ConfigError("[random.axes] are given but [random] samples is 0")
        max_runs = integer("max_runs", data.get("max_runs", DEFAULT_MAX_RUNS), low=1)
        return cls(base=data["base"], grid=dict(grid), random_axes=dict(axes), samples=samples if axes else 0,
                   random_seed=seed, max_runs=max_runs)

    @property
    def axes(self) -> list[str]:
        return [*self.grid, *self.random_axes]

    @property
    def size(self) -> int:
        """The number of runs of the plan, counted without expanding it."""
        return math.prod(len(values) for values in self.grid.values()) * max(self.samples, 1)

    def runs(self) -> list[Run]:
        """The plan: every grid point (in the order written, last axis fastest), each combined with
        every random draw; a pure function of the sweep file (expanded once)."""
        return list(self._plan)

    @functools.cached_property
    def _plan(self) -> tuple[Run, ...]:
        rng = np.random.default_rng(self.random_seed)
        draws = [{name: _draw(rng, spec) for name, spec in self.random_axes.items()} for _ in range(self.samples)]
        points = [dict(zip(self.grid, combo)) for combo in itertools.product(*self.grid.values())]
        combined = [{**point, **draw} for point in points for draw in (draws or [{}])]
        return tuple(Run(i, values) for i, values in enumerate(combined))

    def fingerprint(self) -> str:
        """Hash of the plan: an output folder belongs to one plan."""
        text = json.dumps({"base": self.base, "runs": [r.values for r in self.runs()]}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def experiment_for(base: dict[str, Any], values: dict[str, Any]) -> tuple[ExperimentConfig, dict[str, float]]:
    """The run's experiment (base with the axis values set) and its gain_scale factors."""
    data = copy.deepcopy(base)
    scales = {}
    for name, value in values.items():
        if name in ("controller", "seed"):
            data[name] = value
            continue
        table, _, option = name.partition(".")
        if table == "gain_scale":
            scales[option] = value
        else:
            data.setdefault(table, {})[option] = value
    return ExperimentConfig.from_dict(data, source="sweep run"), scales


def prepare(base: dict[str, Any], values: dict[str, Any]) -> Prepared:
    """The run, validated and built; gain_scale factors multiply the controller's resolved option."""
    config, scales = experiment_for(base, values)
    prepared = Prepared(config)
    if not scales:
        return prepared
    options = dict(config.controller_options)
    for option, factor in scales.items():
        if isinstance(factor, bool) or not isinstance(factor, (int, float)) or not math.isfinite(factor) \
                or factor <= 0:
            raise ConfigError(f"gain_scale.{option} must be a positive number, got {factor!r}")
        current = getattr(prepared.controller.options, option, None)
        numeric = isinstance(current, float) or (isinstance(current, tuple) and current
                                                 and all(isinstance(v, float) for v in current))
        if not numeric:
            raise ConfigError(f"gain_scale.{option}: controller {config.controller!r} has no real-valued "
                              f"option {option!r}")
        scaled = np.asarray(current) * factor
        options[option] = float(scaled) if scaled.ndim == 0 else tuple(float(v) for v in scaled)
    return Prepared(ExperimentConfig(config.controller, config.seed, config.robot, options, config.scenario,
                                     config.plant, config.sensor))
