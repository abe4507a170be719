"""The `nnsmc` command line. Bad input exits with status 2 and a one-line message, no traceback."""

from __future__ import annotations

import errno
import sys
import threading
import warnings
from datetime import datetime
from pathlib import Path
from typing import NoReturn

import click

from ._click_types import robot_options
from .errors import ConfigError, NnsmcError
from .interrupts import stop_requests
from .model.robots import DEFAULT_ROBOT


def _default_out(kind: str) -> Path:
    return Path("results") / f"{kind}-{datetime.now().strftime('%Y%m%d-%H%M%S')}"


def _figure_options(command):
    """--format and --dpi: how a command writes its figures (nnsmc.analysis.plotting.FigureStyle)."""
    command = click.option("--dpi", type=click.IntRange(min=10, max=2400), default=120, show_default=True,
                           help="Resolution of raster figures (png).")(command)
    return click.option("--format", "figure_format", type=click.Choice(["png", "pdf", "svg"]), default="png",
                        show_default=True, help="File format of the figures.")(command)


def _paper_options(command):
    """--duration, --n-changes and --payload-kg: the `paper` scenario shortened (its payload changes
    past the duration dropped), with other changes, or with a payload of its own."""
    command = click.option("--payload-kg", type=click.FloatRange(min=0.0, min_open=True), default=None,
                           help="The payload of `paper` (default: sized to the arm, docs/ROBOT.md).")(command)
    command = click.option("--n-changes", type=click.IntRange(min=0), default=None,
                           help="Payload changes of `paper` (default: its 4, or those before --duration).")(command)
    return click.option("--duration", type=float, default=None,
                        help="Simulated seconds of `paper` (default: its 25 s); the payload changes after it are "
                             "dropped.")(command)


def _paper_table(duration: float | None, n_changes: int | None, payload_kg: float | None = None) -> dict[str, object]:
    """The [scenario] table of `paper` for --duration, --n-changes and --payload-kg."""
    from .sim.scenarios import paper_changes_before

    table: dict[str, object] = {"name": "paper"}
    if duration is not None:
        table["duration_s"] = duration
    if n_changes is not None or duration is not None:
        table["n_changes"] = n_changes if n_changes is not None else paper_changes_before(duration)
    if payload_kg is not None:
        table["payload_kg"] = payload_kg
    return table


def _style(figure_format: str, dpi: int):
    from .analysis.plotting import FigureStyle

    return FigureStyle(figure_format, dpi)


class _Group(click.Group):
    """Every refusal is one line `error: ...` on stderr with exit status 2: click's own usage errors,
    the package's errors, and an operating system's refusal (a folder that cannot be written).
    The first SIGINT or SIGTERM stops any command (interrupts.stop_requests; later ones are
    ignored), with one line `interrupted` and status 130 unless the command reports its own stop.
    Warnings are one line `warning: ...`."""

    def main(self, *args, standalone_mode: bool = True, **kwargs):
        if not standalone_mode:
            return super().main(*args, standalone_mode=False, **kwargs)
        warnings.showwarning = _show_warning
        try:
            with stop_requests():
                status = super().main(*args, standalone_mode=False, **kwargs)
        except click.UsageError as exc:
            hint = f"; see '{exc.ctx.command_path} --help'" if exc.ctx is not None else ""
            _refuse(exc.format_message().rstrip(".") + hint)
        except click.ClickException as exc:
            _refuse(exc.format_message())
        except NnsmcError as exc:
            _refuse(str(exc))
        except OSError as exc:
            if exc.errno == errno.EPIPE:    # the reader of our output went away
                sys.exit(1)
            _refuse(f"{exc.filename}: {exc.strerror}" if exc.filename else str(exc))
        except (click.Abort, KeyboardInterrupt):
            click.echo("interrupted", err=True)
            sys.exit(130)
        sys.exit(status if isinstance(status, int) else 0)


def _refuse(message: str) -> NoReturn:
    click.echo(f"error: {' '.join(message.split())}", err=True)
    sys.exit(2)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    click.echo(f"warning: {message}", err=True)


@click.group(cls=_Group)
@click.version_option(package_name="nnsmc")
def main() -> None:
    """Neural-network sliding-mode control of any fixed-base serial robot arm, simulated: built-in arms,
    URDF or MJCF files, generated arms; the paper's direct-drive 3-DOF arm by default."""


@main.command()
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Output folder (default: results/demo-TIMESTAMP).")
@click.option("--duration", type=float, default=None, help="Simulated seconds (default: the scenario's).")
@_figure_options
@click.option("--force", is_flag=True, help="Replace an earlier nnsmc output in a non-empty --out.")
def demo(out: Path | None, duration: float | None, figure_format: str, dpi: int, force: bool) -> None:
    """PD control through a PTP move to 1 rad on all joints and a payload step; writes a plot."""
    from .studies.configuration import demo_config
    from .studies.summaries import demo_report

    out = out if out is not None else _default_out("demo")
    click.echo(demo_report(_run_with_progress([demo_config(duration)], out, _style(figure_format, dpi), force)))
    click.echo(f"wrote {out}")


def _controller_list(text: str | None) -> list[str] | None:
    """The names given to --controllers (None if the option was not given); an empty list or an
    unknown name is a usage error (exit status 2)."""
    if text is None:
        return None
    from .controllers import controller_names

    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise click.BadParameter("give at least one controller", param_hint="--controllers")
    unknown = [n for n in names if n not in controller_names()]
    if unknown:
        raise click.BadParameter(f"unknown controller(s) {unknown}; known: {controller_names()}",
                                 param_hint="--controllers")
    return names


class _ProgressBar:
    """A tqdm bar over all samples of all runs, labelled with the running one; `update(label, k, n)`
    needs a label per run (compare's are SCENARIO/CONTROLLER), and k = n - 1 completes the run. It
    appears at the first sample, so that a refusal before any run prints nothing but its error line.
    A second bar under it counts the figures written of those queued (`figures`), which go on being
    drawn after the last sample."""

    def __init__(self, total: int) -> None:
        self.total = total
        self._bar = None
        self._figures = None
        self._figures_lock = threading.Lock()      # `figures` is told from the figure pool's thread
        self._done: dict[str, int] = {}

    def update(self, label: str, k: int, n: int) -> None:
        if k % 250 == 0 or k == n - 1:
            if self._bar is None:
                from tqdm import tqdm

                self._bar = tqdm(total=self.total, unit="sample", unit_scale=True, dynamic_ncols=True,
                                 mininterval=0.5)
            reached = n if k == n - 1 else k
            self._bar.set_description(label)
            self._bar.update(reached - self._done.get(label, 0))
            self._done[label] = reached
            if k == n - 1:
                self._bar.refresh()     # a finished run shows at once, not at the next sample's update

    def figures(self, written: int, queued: int) -> None:
        with self._figures_lock:
            if self._figures is None:
                from tqdm import tqdm

                self._figures = tqdm(total=queued, unit="figure", desc="figures written", position=1,
                                     dynamic_ncols=True, mininterval=0.5)
            self._figures.total = queued
            self._figures.update(written - self._figures.n)

    def note(self, line: str) -> None:
        """One line on stderr, above the bar once it is shown."""
        if self._bar is None:
            click.echo(line, err=True)
        else:
            self._bar.write(line, file=sys.stderr)

    @property
    def n(self) -> int:
        """Samples counted so far."""
        return 0 if self._bar is None else self._bar.n

    def close(self) -> None:
        for bar in (self._figures, self._bar):
            if bar is not None:
                bar.close()


def _run_with_progress(configs, out: Path, style, force: bool) -> dict:
    """run_experiments under a progress bar; the summary."""
    from .studies.configuration import Prepared
    from .studies.running import run_experiments

    total = sum(Prepared(c).scenario.n_samples for c in configs)
    bar = _ProgressBar(total)
    try:
        return run_experiments(configs, out, progress=bar.update, notify=bar.note, figures_progress=bar.figures,
                               style=style, force=force)
    finally:
        bar.close()


def _run_and_report(configs, out: Path, style, force: bool) -> None:
    summary = _run_with_progress(configs, out, style, force)
    click.echo((out / "summary.md").read_text())
    diverged = [n for n, s in summary["controllers"].items() if s["diverged"]]
    if diverged:
        click.echo(f"diverged: {', '.join(diverged)} (their records up to the stop are written)")
    click.echo(f"wrote {out}")


@main.command()
@click.option("--controllers", default="cnnsmc,dnnsmc,scnnsmc,sdnnsmc", show_default=True,
              help="Comma-separated controller names.")
@_paper_options
@click.option("--preset", type=click.Choice(["tuned", "paper", "paper-si"]), default="tuned", show_default=True,
              help="Gain preset of the neural-network controllers (docs/CONTROLLERS.md).")
@robot_options(DEFAULT_ROBOT)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the initial weights (and sensor noise).")
@click.option("--plant", type=click.Choice(["analytic", "mujoco"]), default="analytic", show_default=True,
              help="The simulated arm: this package's dynamics or MuJoCo.")
@click.option("--mismatch", default="", metavar="mass=F,friction=F,payload=F,armature=R",
              help="Scale the plant's masses, friction and payloads against the controllers' nominal model, "
                   "and add an armature it does not know (a share of each joint's own inertia).")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Output folder (default: results/reproduce-TIMESTAMP).")
@_figure_options
@click.option("--force", is_flag=True, help="Replace an earlier nnsmc output in a non-empty --out.")
def reproduce(controllers: str, duration: float | None, n_changes: int | None, payload_kg: float | None, preset: str, robot: str, tip: str | None,
              freeze: dict[str, float] | None, seed: int, plant: str, mismatch: str, out: Path | None,
              figure_format: str, dpi: int, force: bool) -> None:
    """Run the paper's experiment (scenario `paper`) with each controller and compare with the paper."""
    from .controllers.nnsmc import NNSMCOptions
    from .studies.configuration import ExperimentConfig, robot_table

    names = _controller_list(controllers)
    scen = _paper_table(duration, n_changes, payload_kg)
    plant_spec = {"name": plant, **_parse_mismatch(mismatch)}
    arm = robot_table(robot, tip, freeze)
    configs = [ExperimentConfig(n, seed=seed, robot=arm, scenario=scen, plant=plant_spec,
                                controller_options={"preset": preset} if _takes_preset(n, NNSMCOptions) else {})
               for n in names]
    _run_and_report(configs, out if out is not None else _default_out("reproduce"), _style(figure_format, dpi), force)


def _robot_given(robot: str | None, tip: str | None, freeze: dict[str, float] | None, instead: str) -> bool:
    """True when --robot replaces `instead`; --tip or --freeze without it is a usage error."""
    if robot is None and (tip is not None or freeze):
        raise click.UsageError(f"--tip and --freeze apply to the arm of --robot FILE, which replaces {instead}; "
                               f"give --robot, or set tip and freeze in the file")
    return robot is not None


_MISMATCH_KEYS = {"mass": "mass_scale", "friction": "friction_scale", "payload": "payload_scale",
                  "armature": "armature_ratio"}     # --mismatch KEY=F: the plant options they set


def _parse_mismatch(text: str) -> dict[str, float]:
    """"mass=1.3,friction=0.7,armature=0.2" -> {"mass_scale": 1.3, "friction_scale": 0.7,
    "armature_ratio": 0.2}; scale factors > 0, the armature ratio >= 0 (docs/SIMULATION.md)."""
    out: dict[str, float] = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        key, sep, value = item.partition("=")
        if not sep or key.strip() not in _MISMATCH_KEYS:
            raise click.BadParameter(f"{item!r}: expected mass=F, friction=F, payload=F or armature=R",
                                     param_hint="--mismatch")
        try:
            factor = float(value)
        except ValueError:
            raise click.BadParameter(f"{item!r}: {value!r} is not a number", param_hint="--mismatch") from None
        ratio = key.strip() == "armature"
        if not (factor >= 0 if ratio else factor > 0) or factor == float("inf"):
            raise click.BadParameter(f"{item!r}: the {'ratio' if ratio else 'factor'} must be a finite number "
                                     f"{'>= 0' if ratio else '> 0'}", param_hint="--mismatch")
        out[_MISMATCH_KEYS[key.strip()]] = factor
    return out


def _takes_preset(name: str, options_type: type) -> bool:
    from .controllers import controller_options

    return controller_options(name) is options_type


@main.command()
@click.option("--controllers", default=None, help="Comma-separated controller names (default: all registered).")
@click.option("--plant", type=click.Choice(["analytic", "mujoco"]), default="analytic", show_default=True,
              help="The simulated arm.")
@click.option("--mismatch", default="", metavar="mass=F,friction=F,payload=F,armature=R",
              help="Scale the plant's masses, friction and payloads against the controllers' nominal model, "
                   "and add an armature it does not know (a share of each joint's own inertia).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Seed of every run.")
@robot_options(DEFAULT_ROBOT)
@_paper_options
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Output folder (default: results/compare-TIMESTAMP).")
@_figure_options
@click.option("--force", is_flag=True, help="Replace an earlier nnsmc output in a non-empty --out.")
def compare(controllers: str | None, plant: str, mismatch: str, seed: int, robot: str, tip: str | None,
            freeze: dict[str, float] | None, duration: float | None, n_changes: int | None,
            payload_kg: float | None, out: Path | None,
            figure_format: str, dpi: int, force: bool) -> None:
    """Every controller on the `paper` and `circle` scenarios: metrics, plots, and who wins where."""
    from .controllers import controller_names
    from .sim.scenarios import scenario
    from .studies.configuration import build_robot, robot_table
    from .studies.running import COMPARE_SCENARIOS, run_comparison

    names = _controller_list(controllers) or controller_names()
    plant_spec = {"name": plant, **_parse_mismatch(mismatch)}
    out = out if out is not None else _default_out("compare")
    table = robot_table(robot, tip, freeze)
    arm = build_robot(table)
    options = {"paper": _paper_table(duration, n_changes, payload_kg)}
    tables = [options.get(name, {"name": name}) for name in COMPARE_SCENARIOS]
    total = len(names) * sum(scenario(t["name"], arm, **{k: v for k, v in t.items() if k != "name"}).n_samples
                             for t in tables)
    bar = _ProgressBar(total)
    try:
        run_comparison(names, out, plant=plant_spec, seed=seed, robot=table, scenarios=options,
                       progress=bar.update, notify=bar.note,
                       figures_progress=bar.figures, style=_style(figure_format, dpi), force=force)
    finally:
        bar.close()
    click.echo((out / "compare.md").read_text())
    click.echo(f"wrote {out}")


@main.command()
@click.argument("config", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Output folder (default: results/run-TIMESTAMP).")
@robot_options(None)
@_figure_options
@click.option("--force", is_flag=True, help="Replace an earlier nnsmc output in a non-empty --out.")
def run(config: Path, out: Path | None, robot: str | None, tip: str | None, freeze: dict[str, float] | None,
        figure_format: str, dpi: int, force: bool) -> None:
    """Run one experiment described in a TOML file (see the README for an example)."""
    from dataclasses import replace

    from .studies.configuration import ExperimentConfig, robot_table

    other_arm = _robot_given(robot, tip, freeze, "the file's [robot]")
    experiment = ExperimentConfig.from_toml(config)
    if other_arm:
        experiment = replace(experiment, robot=robot_table(robot, tip, freeze))
    _run_and_report([experiment], out if out is not None else _default_out("run"), _style(figure_format, dpi), force)


@main.command()
@click.argument("sweep_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Output folder (default: results/sweep-<file name>); rerunning into it completes a sweep.")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Local worker processes (default: one per core).")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Run on this Dask distributed scheduler (tcp://host:port) instead of local processes.")
@click.option("--max-runs", type=click.IntRange(min=1), default=None,
              help="Refuse larger sweeps without --yes (default: the file's max_runs, else 2000).")
@click.option("--yes", is_flag=True, help="Run a sweep larger than the maximum.")
@robot_options(None)
@_figure_options
def sweep(sweep_file: Path, out: Path | None, workers: int | None, scheduler: str | None, max_runs: int | None,
          yes: bool, robot: str | None, tip: str | None, freeze: dict[str, float] | None, figure_format: str,
          dpi: int) -> None:
    """Run every variation of a base experiment given in a sweep file (see docs/SWEEPS.md)."""
    from ._extras import require
    from .studies.sweeps.run import sweep as run_sweep_spec
    from .studies.sweeps.spec import Sweep

    require("pyarrow", "sweeps", "nnsmc sweep")

    if scheduler is not None and workers is not None:
        raise click.UsageError("--workers applies to the local pool; a Dask cluster brings its own workers")
    other_arm = _robot_given(robot, tip, freeze, "the file's [base.robot]")
    spec = Sweep.from_toml(sweep_file)
    if other_arm:
        from dataclasses import replace

        from .studies.configuration import robot_table

        spec = replace(spec, base={**spec.base, "robot": robot_table(robot, tip, freeze)})
    out = out if out is not None else Path("results") / f"sweep-{sweep_file.stem}"
    bar = None
    failed = 0

    def start(executor: str) -> None:
        nonlocal bar
        from tqdm import tqdm

        click.echo(f"{spec.size} runs on a {executor}; writing {out}")
        bar = tqdm(total=spec.size, unit="run", dynamic_ncols=True)

    def update(row: dict) -> None:
        nonlocal failed
        failed += bool(row.get("error"))
        bar.update(1)
        bar.set_postfix(failed=failed)

    try:
        outcome = run_sweep_spec(spec, scheduler, out=out, workers=workers, progress=update, max_runs=max_runs,
                                 yes=yes, style=_style(figure_format, dpi), title=f"Sweep `{sweep_file.name}`",
                                 starting=start)
    finally:
        if bar is not None:
            bar.close()
    done = len(outcome.table)
    click.echo(f"{done} of {outcome.planned} runs finished ({outcome.ran} now, {outcome.failed} failed or "
               f"diverged); table: {out / 'sweep.parquet'}, {out / 'sweep.csv'}")
    if outcome.interrupted:
        click.echo("interrupted: run the same command again to complete the missing runs", err=True)
        sys.exit(130)
    click.echo(outcome.report.read_text() if outcome.report else "")


@main.command()
@click.option("--controllers", default=None, help="Comma-separated controller names (default: all registered).")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("results/tuning"),
              show_default=True, help="Output folder; rerunning into it resumes an interrupted tuning.")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Local worker processes (default: one per core).")
@click.option("--seeds", default="0,1,2", show_default=True, help="Comma-separated weight seeds of the score.")
@click.option("--samples", type=click.IntRange(min=0), default=30, show_default=True,
              help="Random candidates before the descents.")
@click.option("--starts", type=click.IntRange(min=1), default=2, show_default=True,
              help="Coordinate descents, from the best candidates so far.")
@click.option("--budget", type=click.IntRange(min=1), default=80, show_default=True,
              help="Most candidates one descent asks for.")
@click.option("--check", type=click.IntRange(min=0), default=100, show_default=True,
              help="Score the start and the result on this many seeds after the tuning seeds (0: none).")
@robot_options(DEFAULT_ROBOT)
def tune(controllers: str | None, out: Path, workers: int | None, seeds: str, samples: int, starts: int,
         budget: int, check: int, robot: str, tip: str | None, freeze: dict[str, float] | None) -> None:
    """Search each controller's gains from its defaults by the one procedure of docs/TUNING.md."""
    from tqdm import tqdm

    from .controllers import controller_names
    from .studies.configuration import build_robot, robot_table
    from .studies.outputs import FolderLock
    from .studies.sweeps.executors import LocalPool
    from .studies.tuning import SCORED_SCENARIOS, Procedure, runs_per_controller, write_results
    from .studies.tuning import check as check_result
    from .studies.tuning import tune as tune_controller

    try:
        seed_list = tuple(int(s) for s in seeds.split(","))
    except ValueError:
        raise click.BadParameter(f"not a comma-separated list of integers: {seeds!r}", param_hint="--seeds")
    procedure = Procedure(seeds=seed_list, samples=samples, starts=starts, budget=budget)
    names = _controller_list(controllers) or controller_names()
    table = robot_table(robot, tip, freeze)
    build_robot(table)                          # a robot file that cannot load is refused before any work
    check_seeds = list(range(max(procedure.seeds) + 1, max(procedure.seeds) + 1 + check))
    executor = LocalPool(workers)
    results = []
    with FolderLock(out):
        try:
            for name in names:
                with tqdm(total=runs_per_controller(procedure), desc=name, unit="run", dynamic_ncols=True) as bar:
                    result = tune_controller(name, executor, procedure, robot=table, log=out / f"{name}.jsonl",
                                             progress=bar.update)
                    bar.total = bar.n
                if check_seeds:
                    with tqdm(total=2 * len(check_seeds) * len(SCORED_SCENARIOS), desc=f"{name} held out", unit="run",
                              dynamic_ncols=True) as bar:
                        check_result(result, executor, check_seeds, progress=bar.update)
                results.append(result)
                click.echo(f"{name}: {result.start_score:.1f} -> {result.score:.1f}")
        except KeyboardInterrupt:
            click.echo(f"interrupted: every finished candidate is in {out}; run the same command again to resume",
                       err=True)
            sys.exit(130)
        finally:
            executor.close()
        click.echo(write_results(out, results, procedure))
    click.echo(f"wrote {out}")


@main.command()
@robot_options(DEFAULT_ROBOT)
@click.option("--controller", default="cnnsmc", show_default=True, help="A registered controller.")
@click.option("--scenario", default="paper", show_default=True, help="A registered scenario.")
@click.option("--rate", type=float, default=500.0, show_default=True,
              help="The plant's clock and the controller's sample rate, Hz.")
@click.option("--transport", default="udp", show_default=True, help="udp (loopback) or shm (shared memory).")
@click.option("--duration", type=float, default=None, help="Seconds (default: the scenario's).")
@click.option("--delay-us", type=float, default=0.0, show_default=True, help="Injected delay of every reply, us.")
@click.option("--jitter-us", type=float, default=0.0, show_default=True,
              help="Injected jitter: each reply's delay varies uniformly by up to this much, us.")
@click.option("--loss", type=float, default=0.0, show_default=True,
              help="Probability that a period's measurement is lost.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the controller, the sensor noise and the injected faults.")
@click.option("--period", type=click.Choice(["measured", "nominal"]), default="measured", show_default=True,
              help="The time step the controller's law uses.")
@click.option("--watchdog-misses", type=click.IntRange(min=1), default=20, show_default=True,
              help="Consecutive deadline misses that stop the run.")
@click.option("--port", type=int, default=0, show_default=True, help="The controller's UDP port (0: any free one).")
@click.option("--load", is_flag=True, help="Keep the CPUs the rehearsal does not use busy during the run.")
@click.option("--idle-poll", is_flag=True, help="Keep the rehearsal's CPU from halting between periods "
              "(a SCHED_IDLE spinner on it).")
@click.option("--spin", is_flag=True, help="Both processes busy-wait instead of sleeping, each on a CPU of its own "
              "(needs two; SCHED_FIFO is not asked).")
@click.option("--no-rt", is_flag=True, help="Ask for no real-time setting (pinning, SCHED_FIFO, locked memory).")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Output folder (default: results/rehearse-TIMESTAMP).")
def rehearse(robot: str, tip: str | None, freeze: dict[str, float] | None, controller: str, scenario: str, rate: float, transport: str, duration: float | None, delay_us: float,
             jitter_us: float, loss: float, seed: int, period: str, watchdog_misses: int, port: int, load: bool,
             idle_poll: bool, spin: bool, no_rt: bool, out: Path | None) -> None:
    """The controller in its own process, at the plant's clock, over a real link (docs/REALTIME.md)."""
    from tqdm import tqdm

    from .realtime.faults import Faults
    from .realtime.rehearsal import RehearsalConfig, format_report
    from .realtime.rehearsal import rehearse as run_rehearsal

    config = RehearsalConfig(controller=controller, robot=robot, tip=tip, freeze=freeze or {}, scenario=scenario, duration_s=duration, rate_hz=rate,
                             transport=transport, port=port, seed=seed, period=period,
                             faults=Faults(delay_us=delay_us, jitter_us=jitter_us, loss=loss, seed=seed),
                             watchdog_misses=watchdog_misses, realtime=not no_rt, load=load,
                             idle_poll=idle_poll, spin=spin)
    out = out if out is not None else _default_out("rehearse")
    bars: list = []                  # the bar appears with the first period, after every check passed

    def update(k: int, n: int) -> None:
        if not bars:
            click.echo(f"the clock runs: {n} periods at {rate:g} Hz; Ctrl-C ends the run with everything written",
                       err=True)
            bars.append(tqdm(total=n, unit="period", unit_scale=True, dynamic_ncols=True, mininterval=0.5))
        if k % 250 == 0 or k == n - 1:
            bars[0].update(k + 1 - bars[0].n)

    try:
        timing = run_rehearsal(config, out, on_period=update)
    finally:
        for bar in bars:
            bar.close()
    click.echo(format_report(timing))
    click.echo(f"wrote {out}")
    if timing["status"] == "interrupted":
        sys.exit(130)


@main.group()
def drive() -> None:
    """Drive a real robot's interface (docs/FRANKA.md)."""


@drive.command()
@click.option("--host", required=True, help="The robot's address (a loopback address: a simulated FR3).")
@click.option("--controller", default="cnnsmc", show_default=True, help="Any registered controller.")
@click.option("--scenario", default="paper", show_default=True, help="Any registered scenario, on the fr3.")
@click.option("--options", "scenario_options", default="{}", help="The scenario's options as a JSON object.")
@click.option("--duration", type=float, default=None, help="Seconds of the scenario (default: its own).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True, help="The controller's seed.")
@click.option("--torque-rate", type=float, default=1000.0, show_default=True,
              help="Limit of the torque's rate of change, N m/s (the FR3's); 0: none.")
@click.option("--state", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="A learned controller's state file to start from (a drive writes CONTROLLER_state.npz).")
@click.option("--recover", is_flag=True, help="Call libfranka's automatic_error_recovery before starting.")
@click.option("--realtime", is_flag=True, help="libfranka's enforcing real-time mode (a real-time kernel).")
@click.option("--sim-record", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="A real robot only: the folder of the same drive completed against the simulated FR3.")
@click.option("--yes", is_flag=True, help="A real robot only: move it without asking.")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Output folder (default: results/franka-TIMESTAMP).")
@click.option("--force", is_flag=True, help="Replace an earlier nnsmc output in a non-empty --out.")
def franka(host: str, controller: str, scenario: str, scenario_options: str, duration: float | None, seed: int,
           torque_rate: float, state: Path | None, recover: bool, realtime: bool, sim_record: Path | None, yes: bool, out: Path | None,
           force: bool) -> None:
    """A Franka FR3 through libfranka: any controller in its 1 kHz torque loop (docs/FRANKA.md)."""
    import json

    from tqdm import tqdm

    from .realtime.franka import DriveConfig, check_real_robot, confirm_real_robot, format_report
    from .realtime.franka import drive as run_drive

    try:
        options = json.loads(scenario_options)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"--options is not JSON: {exc}") from None
    if not isinstance(options, dict):
        raise ConfigError(f"--options must be a JSON object, got {scenario_options!r}")
    config = DriveConfig(host, controller, scenario, duration, options, seed=seed, recover=recover,
                         realtime=realtime, torque_rate_Nm_s=torque_rate or None, state=state)
    check_real_robot(config, sim_record)
    confirm_real_robot(config, yes, lambda question: click.confirm(question, default=False, err=True))
    out = out if out is not None else _default_out("franka")
    bars: list = []

    def update(k: int, n: int) -> None:
        if not bars:
            bars.append(tqdm(total=n, unit="period", unit_scale=True, dynamic_ncols=True, mininterval=0.5))
        if k % 250 == 0 or k == n:
            bars[0].update(k - bars[0].n)

    try:
        timing = run_drive(config, out, force=force, on_period=update)
    finally:
        for bar in bars:
            bar.close()
    click.echo(format_report(timing))
    click.echo(f"wrote {out}")
    if timing["status"] == "interrupted":
        sys.exit(130)


@main.command()
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Also write the figures as JSON to this file.")
@click.option("--repeats", type=click.IntRange(min=100), default=20000, show_default=True,
              help="Timed calls of each controller step.")
@click.option("--controllers", default=None, help="Comma-separated controller names (default: all).")
@click.option("--runs", type=click.IntRange(min=1), default=5, show_default=True,
              help="Whole-scenario runs per controller on the analytic plant (the median is reported).")
@click.option("--no-mujoco", is_flag=True, help="Skip the MuJoCo-plant runs.")
@click.option("--no-startup", is_flag=True, help="Skip timing `nnsmc reproduce` cold and warm (about 40 s).")
@robot_options(DEFAULT_ROBOT)
def bench(out: Path | None, repeats: int, controllers: str | None, runs: int, no_mujoco: bool,
          no_startup: bool, robot: str, tip: str | None, freeze: dict[str, float] | None) -> None:
    """Measure step times, whole-scenario speed on both plants, memory and start-up (docs/PERFORMANCE.md);
    the controller stages on --robot (memory, the Gymnasium environment and start-up on the default arm)."""
    from tqdm import tqdm

    from .studies.bench import format_report, run_benchmarks, stages
    from .studies.configuration import build_robot, robot_table
    from .studies.outputs import check_file
    from .studies.running import write_json

    names = _controller_list(controllers)
    arm = build_robot(robot_table(robot, tip, freeze))     # checked before check_file makes the folders of --out
    if out is not None:
        check_file(out)
    with tqdm(total=len(stages(names, startup=not no_startup)), unit="stage", dynamic_ncols=True) as bar:
        def begin(stage: str) -> None:
            if bar.desc:                    # a stage has run before this one: it is done
                bar.update(1)
            bar.set_description(stage)
        report = run_benchmarks(repeats=repeats, controllers=names, runs=runs, mujoco=not no_mujoco,
                                startup=not no_startup, robot=arm, progress=begin)
        bar.update(1)
    click.echo(format_report(report))
    if out is not None:
        write_json(out, report)
        click.echo(f"wrote {out}")


if __name__ == "__main__":  # pragma: no cover
    main()
