"""The one tuning procedure behind every controller's default gains (docs/TUNING.md).

Score of a candidate (a value for each tuned option; lower is better): the worst, over the weight
seeds, of the sum of two run scores, one for the `paper` scenario and one for a 5 s hold of a 4 kg
payload at 1 rad from rest (where a learning loop that is too fast falls into a limit cycle). Score of
one run, in mm, s and N m/s:

    PTP peak + largest load-change peak + 5 x the sum of the settling times (10 s for a phase that
    never settles) + 20 x the seconds at a torque limit + the torque variation summed over joints / 100

and 10^4 for a run that diverges or fails.

The procedure, identical for every controller, from its current defaults (the start):

1. Random stage: the start and `samples` candidates that multiply each tuned option's whole vector by
   one log-uniform factor in [1/4, 4] (drawn from `draw_seed`).
2. From each of the `starts` best of those, coordinate descent: each element of each tuned option in
   turn is multiplied by 1/4, 1/2, 2 and 4 (evaluated in parallel) and the best is kept if it lowers
   the score; after a pass that lowers nothing the factors become 1/sqrt(2) and sqrt(2); the descent
   ends when a pass with those lowers nothing or when it has asked for `budget` candidates.
3. The best end point is the result.
4. Check (`check`): the start and the result are scored on held-out seeds; the result is adopted
   only if its mean held-out score is below the start's.

A run of the procedure is a pure function of the controller, its start and the procedure's settings:
its log (one JSON line per candidate) lets an interrupted tuning resume where it stopped.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Union

import numpy as np

from .._atomic import naming, write_file
from .._validation import checked, integer, set_fields
from ..controllers import make_controller
from ..errors import ConfigError
from ..model.random_arms import HELD_OUT_SEEDS, TUNING_SEEDS
from ..model.robot import Robot
from ..model.robots import DEFAULT_ROBOT
from .configuration import build_robot
from .running import write_json
from .sweeps.runner import summarize
from .sweeps.spec import Run

Gains = dict[str, Union[float, tuple[float, ...]]]

TUNED_OPTIONS: dict[str, tuple[str, ...]] = {
    "pd": ("kp", "kd"),
    "cnnsmc": ("d", "eta"), "dnnsmc": ("d", "eta"), "scnnsmc": ("d", "eta"), "sdnnsmc": ("d", "eta"),
    "ctc": ("kp", "kd"),
    "smc": ("lam", "kd", "k"),
    "adaptive": ("kv", "f", "g"),
}
SCORED_SCENARIOS: tuple[dict[str, Any], ...] = (
    {"scenario.name": "paper"},
    {"scenario.name": "hold", "scenario.payload_kg": 4.0, "scenario.duration_s": 5.0},
)
FAILED = 1e4
UNSETTLED_S = 10.0
COARSE = (0.25, 0.5, 2.0, 4.0)
FINE = (2.0 ** -0.5, 2.0 ** 0.5)
DRAW_RANGE = (0.25, 4.0)


def run_score(summary: dict[str, Any]) -> float:
    """The score of one run from its summary (module docstring)."""
    if summary["diverged"]:
        return FAILED
    settling = [summary["ptp_settling_time_s"], *summary["load_settling_time_s"]]
    return (summary["ptp_peak_error_mm"] + max(summary["load_peak_error_mm"], default=0.0)
            + 5.0 * sum(UNSETTLED_S if t is None else t for t in settling)
            + 20.0 * sum(summary["saturation_time_s"])
            + sum(summary["torque_variation_Nm_per_s"]) / 100.0)


def score_run(base: dict[str, Any], run: Run) -> dict[str, Any]:
    """One run of a candidate, in a worker: its score and whether it ran (a diverging run did, one
    that raised did not), never an exception."""
    try:
        summary = summarize(base, run)
    except Exception as exc:  # noqa: BLE001 - a failing candidate scores FAILED, the tuning goes on
        return {"run": run.index, "score": FAILED, "error": f"{type(exc).__name__}: {exc}", "ran": False}
    return {"run": run.index, "score": run_score(summary), "error": summary["message"] if summary["diverged"] else "",
            "ran": True}


@dataclass(frozen=True)
class Procedure:
    """The settings of the procedure (module docstring); the defaults are the ones every preset used."""

    seeds: tuple[int, ...] = (0, 1, 2)
    samples: int = 30
    starts: int = 2
    budget: int = 80
    draw_seed: int = 1

    def __post_init__(self) -> None:
        seeds = tuple(integer("seed", s, low=0) for s in self.seeds)
        if not seeds:
            raise ConfigError("give at least one seed")
        set_fields(self, seeds=seeds)
        checked(self, "samples", integer, low=0)
        checked(self, "starts", integer, low=1)
        checked(self, "budget", integer, low=1)
        checked(self, "draw_seed", integer, low=0)


@dataclass
class TuningResult:
    """What one tuning found: the start and the best candidate with their scores, and every candidate."""

    controller: str
    start: Gains
    start_score: float
    best: Gains
    score: float
    history: list[dict[str, Any]] = field(default_factory=list)
    robot: str | dict[str, Any] = DEFAULT_ROBOT      # a built-in name, a file, or a [robot] table
    checked: dict[str, list[float]] = field(default_factory=dict)   # held-out seed scores (check())
    check_seeds: list[int] = field(default_factory=list)

    @property
    def change(self) -> float:
        return (self.score - self.start_score) / self.start_score

    @property
    def adopts_result(self) -> bool:
        """Whether the result replaces the start: its mean score on the held-out seeds (check()) is
        below the start's (a search over three seeds can find a point that fails on others); True
        when nothing was checked."""
        return not self.checked or bool(np.mean(self.checked["tuned"]) < np.mean(self.checked["start"]))

    @property
    def adopted(self) -> Gains:
        return self.best if self.adopts_result else self.start

    def as_dict(self) -> dict[str, Any]:
        return {"robot": self.robot, "start": self.start, "start_score": self.start_score, "tuned": self.best,
                "score": self.score,
                "candidates": len(self.history), "check_seeds": self.check_seeds, "held_out": self.checked,
                "adopted": self.adopted}


def tuned_options(controller: str) -> tuple[str, ...]:
    """The options the procedure searches: TUNED_OPTIONS for the built-in controllers, the class's
    `tuned_options` for a plug-in."""
    from ..controllers.base import controller_class

    names = TUNED_OPTIONS.get(controller) or controller_class(controller).tuned_options
    if not names:
        raise ConfigError(f"no tuned options for controller {controller!r} (a plug-in declares `tuned_options`)")
    return names


def start_gains(controller: str, robot: Robot | None = None) -> Gains:
    """The controller's current defaults of its tuned options on `robot` (default_robot())."""
    options = make_controller(controller, robot).options
    return {name: _plain(getattr(options, name)) for name in tuned_options(controller)}


def _plain(value: Any) -> float | tuple[float, ...]:
    return tuple(float(v) for v in value) if isinstance(value, (tuple, list)) else float(value)


def _jsonable(gains: Gains) -> dict[str, float | list[float]]:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in gains.items()}


def _key(gains: Gains) -> str:
    return json.dumps(_jsonable(gains), sort_keys=True)


def _scaled(gains: Gains, option: str, index: int | None, factor: float) -> Gains:
    """gains with one element (index) or the whole of one option (index None) times factor."""
    value = gains[option]
    if isinstance(value, float):
        new: float | tuple[float, ...] = value * factor
    else:
        new = tuple(v * factor if index is None or i == index else v for i, v in enumerate(value))
    return {**gains, option: new}


def _coordinates(gains: Gains) -> list[tuple[str, int | None]]:
    return [(name, i) for name, value in gains.items()
            for i in ([None] if isinstance(value, float) else range(len(value)))]


def random_candidates(start: Gains, samples: int, draw_seed: int) -> list[Gains]:
    """Stage 1's draws: each tuned option's whole vector times one log-uniform factor in DRAW_RANGE."""
    rng = np.random.default_rng(draw_seed)
    low, high = np.log(DRAW_RANGE)
    out = []
    for _ in range(samples):
        gains = dict(start)
        for name in start:
            gains = _scaled(gains, name, None, float(np.exp(rng.uniform(low, high))))
        out.append(gains)
    return out


class _Evaluator:
    """Scores candidates on an executor (sweeps.executors), remembering every score; the log is one
    JSON line per candidate after a header line, and a log of the same tuning is read back first."""

    def __init__(self, base: dict[str, Any], executor, procedure: Procedure, header: dict[str, Any],
                 log: Path | None, progress: Callable[[int], None] | None) -> None:
        self.base, self.executor, self.procedure = base, executor, procedure
        self.log, self.progress = log, progress
        self.scores: dict[str, float] = {}
        self.history: list[dict[str, Any]] = []
        if log is not None:
            self._open(log, header)

    def _open(self, log: Path, header: dict[str, Any]) -> None:
        if log.exists() and log.stat().st_size:
            lines = log.read_text().splitlines()
            if json.loads(lines[0]) != header:
                raise ConfigError(f"{log} belongs to another tuning (other start or settings); "
                                  "use another --out or delete it")
            for line in lines[1:]:
                try:
                    record = json.loads(line)
                except json.JSONDecodeError:   # a line cut short by a kill: evaluated again
                    continue
                self.scores[_key(record["gains"])] = record["score"]
                self.history.append(record)
            return
        log.parent.mkdir(parents=True, exist_ok=True)
        write_file(log, json.dumps(header) + "\n")

    def __call__(self, candidates: Sequence[Gains], stage: str) -> list[float]:
        new = {_key(g): g for g in candidates if _key(g) not in self.scores}
        scored = seed_scores(self.base, self.executor, list(new.values()), self.procedure.seeds, self.progress)
        for key, (per_seed, errors, ran) in zip(new, scored):
            self.scores[key] = max(per_seed)
            record = {"stage": stage, "gains": json.loads(key), "score": self.scores[key],
                      "seed_scores": per_seed, "errors": errors[:3], "ran": ran}
            self.history.append(record)
            if self.log is not None:
                with naming(self.log), self.log.open("a") as f:     # a full disk names the log
                    f.write(json.dumps(record) + "\n")
        return [self.scores[_key(g)] for g in candidates]


def base_experiment(controller: str, robot: str | dict[str, Any]) -> dict[str, Any]:
    """The experiment every scored run varies: the controller on the robot, never a generated arm of
    the held-out seeds (model/random_arms.py HELD_OUT_SEEDS: they judge what tuning made)."""
    from .configuration import robot_table

    table = robot_table(robot)
    if "generator" in table and table.get("seed") in HELD_OUT_SEEDS:
        raise ConfigError(f"[robot] seed {table['seed']} is a held-out seed of the generated arms "
                          f"({HELD_OUT_SEEDS.start}-{HELD_OUT_SEEDS.stop - 1}), which no tuning reads: tune on "
                          f"seeds {TUNING_SEEDS.start}-{TUNING_SEEDS.stop - 1}")
    return {"controller": controller, "robot": table}


def seed_scores(base: dict[str, Any], executor, candidates: Sequence[Gains], seeds: Sequence[int],
                progress: Callable[[int], None] | None = None) -> list[tuple[list[float], list[str], int]]:
    """For each candidate: its score on each seed (the sum over SCORED_SCENARIOS), the runs' errors
    and how many of its runs ran (score_run); `base` is base_experiment()."""
    runs, owners = [], []
    for i, gains in enumerate(candidates):
        options = {f"controller_options.{k}": v for k, v in _jsonable(gains).items()}
        for j, seed in enumerate(seeds):
            for scenario in SCORED_SCENARIOS:
                runs.append(Run(len(runs), {"seed": seed, **options, **scenario}))
                owners.append((i, j))
    scores, errors, ran = [[0.0] * len(seeds) for _ in candidates], [[] for _ in candidates], [0] * len(candidates)
    for row in executor.results(score_run, base, runs):
        i, j = owners[row["run"]]
        scores[i][j] += row.get("score", FAILED)
        if row.get("error"):
            errors[i].append(row["error"])
        ran[i] += bool(row.get("ran"))         # a worker that died yields a row without it
        if progress is not None:
            progress(1)
    return list(zip(scores, errors, ran))


def _descend(evaluate: _Evaluator, gains: Gains, score: float, budget: int, stage: str) -> tuple[Gains, float]:
    """Coordinate descent from gains (module docstring, step 2)."""
    asked = 0
    factors = COARSE
    while True:
        improved = False
        for option, index in _coordinates(gains):
            candidates = [_scaled(gains, option, index, f) for f in factors][:budget - asked]
            if not candidates:
                return gains, score
            asked += len(candidates)
            scores = evaluate(candidates, stage)
            best = int(np.argmin(scores))
            if scores[best] < score - 1e-9:
                gains, score, improved = candidates[best], scores[best], True
        if not improved:
            if factors is FINE:
                return gains, score
            factors = FINE


def tune(controller: str, executor, procedure: Procedure = Procedure(), *, robot: str | dict[str, Any] = DEFAULT_ROBOT,
         log: Path | None = None, progress: Callable[[int], None] | None = None) -> TuningResult:
    """Run the procedure for one controller on a built-in robot or a robot file from its current
    defaults on `executor` (a LocalPool or DaskCluster); `progress(1)` after every run; `log` (JSONL)
    makes it resumable. The robot is loaded (and checked) before anything runs; a tuning in which no
    candidate of the random stage ran (every run raised) is a ConfigError with the first error."""
    base = base_experiment(controller, robot)
    start = start_gains(controller, build_robot(base["robot"]))
    header = json.loads(json.dumps({"controller": controller, "robot": robot, "start": _jsonable(start),
                                    "procedure": asdict(procedure), "scenarios": SCORED_SCENARIOS}))
    evaluate = _Evaluator(base, executor, procedure, header, log, progress)
    stage1 = [start, *random_candidates(start, procedure.samples, procedure.draw_seed)]
    scores = evaluate(stage1, "random")
    if not any(record.get("ran", True) for record in evaluate.history):   # logs before "ran": they ran
        first = next((e for record in evaluate.history for e in record["errors"]), "no error recorded")
        raise ConfigError(f"tuning {controller} on {robot}: no candidate ran (all {len(stage1)} failed); the first "
                          f"error: {first}")
    start_score = scores[0]
    order = sorted(range(len(stage1)), key=lambda i: scores[i])
    seeds = list(_distinct((stage1[i], scores[i]) for i in order))[:procedure.starts]
    ends = [_descend(evaluate, g, s, procedure.budget, f"descent {k + 1}") for k, (g, s) in enumerate(seeds)]
    best, score = min(ends, key=lambda e: e[1])
    return TuningResult(controller, start, start_score, best, score, evaluate.history, robot)


def check(result: TuningResult, executor, seeds: Sequence[int],
          progress: Callable[[int], None] | None = None) -> None:
    """Score the start and the result on seeds the tuning did not see (result.checked, per seed)."""
    start, tuned = seed_scores(base_experiment(result.controller, result.robot), executor,
                               [result.start, result.best], seeds, progress)
    result.check_seeds, result.checked = list(seeds), {"start": start[0], "tuned": tuned[0]}


def _distinct(pairs: Iterable[tuple[Gains, float]]) -> Iterable[tuple[Gains, float]]:
    seen = set()
    for gains, score in pairs:
        key = _key(gains)
        if key not in seen:
            seen.add(key)
            yield gains, score


def runs_per_controller(procedure: Procedure) -> int:
    """The most runs one tuning can take (the descents may end sooner)."""
    candidates = procedure.samples + 1 + procedure.starts * procedure.budget
    return candidates * len(procedure.seeds) * len(SCORED_SCENARIOS)


def format_gains(gains: Gains) -> str:
    def number(v: float) -> str:
        return f"{v:.4g}"
    return ", ".join(f"{k} = {number(v) if isinstance(v, float) else '[' + ', '.join(map(number, v)) + ']'}"
                     for k, v in gains.items())


def report(results: Sequence[TuningResult], procedure: Procedure) -> str:
    """A Markdown table of the tunings (with the held-out scores, mean / worst, where checked)."""
    lines = [f"Tuning (seeds {list(procedure.seeds)}, {procedure.samples} draws, {procedure.starts} descents of at "
             f"most {procedure.budget} candidates)", "",
             "| controller | start score | tuned score | change | candidates | held-out start | held-out tuned "
             "| adopted | tuned gains |", "|---|---|---|---|---|---|---|---|---|"]

    def spread(scores: list[float] | None) -> str:
        return f"{np.mean(scores):.1f} / {max(scores):.1f}" if scores else "-"
    for r in results:
        adopted = "tuned" if r.adopts_result else "start"
        lines.append(f"| {r.controller} | {r.start_score:.1f} | {r.score:.1f} | {r.change:+.0%} | {len(r.history)} | "
                     f"{spread(r.checked.get('start'))} | {spread(r.checked.get('tuned'))} | {adopted} | "
                     f"{format_gains(r.best)} |")
    if any(r.check_seeds for r in results):
        seeds = next(r.check_seeds for r in results if r.check_seeds)
        lines += ["", f"Held out: the score on seeds {seeds[0]}-{seeds[-1]}, which the tuning did not see "
                      "(mean / worst over them). Adopted: the tuned gains if their held-out mean is lower, "
                      "else the start."]
    return "\n".join(lines) + "\n"


def write_results(out: Path, results: Sequence[TuningResult], procedure: Procedure) -> str:
    """tuning.md (the report, also returned) and tuning.json (every result) in out."""
    text = report(results, procedure)
    write_file(out / "tuning.md", text)
    write_json(out / "tuning.json", {"procedure": asdict(procedure),
                                     "controllers": {r.controller: r.as_dict() for r in results}})
    return text
