"""The commands of studies over many runs: sweep, tune, bench."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from .._click_types import robot_options
from ..model.robots import DEFAULT_ROBOT
from .options import _controller_list, _figure_options, _robot_given, _style


@click.command()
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
    from .._extras import require
    from ..studies.sweeps.run import sweep as run_sweep_spec
    from ..studies.sweeps.spec import Sweep

    require("pyarrow", "sweeps", "nnsmc sweep")

    if scheduler is not None and workers is not None:
        raise click.UsageError("--workers applies to the local pool; a Dask cluster brings its own workers")
    other_arm = _robot_given(robot, tip, freeze, "the file's [base.robot]")
    spec = Sweep.from_toml(sweep_file)
    if other_arm:
        from dataclasses import replace

        from ..studies.configuration import robot_table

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


@click.command()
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

    from ..controllers import controller_names
    from ..studies.configuration import build_robot, robot_table
    from ..studies.outputs import FolderLock
    from ..studies.sweeps.executors import LocalPool
    from ..studies.tuning import SCORED_SCENARIOS, Procedure, runs_per_controller, write_results
    from ..studies.tuning import check as check_result
    from ..studies.tuning import tune as tune_controller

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


@click.command()
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Also write the figures as JSON to this file.")
@click.option("--repeats", type=click.IntRange(min=100), default=20000, show_default=True,
              help="Timed calls of each controller step.")
@click.option("--controllers", default=None, help="Comma-separated controller names (default: all).")
@click.option("--runs", type=click.IntRange(min=1), default=5, show_default=True,
              help="Whole-scenario runs per controller on the analytic plant (the median is reported).")
@click.option("--no-mujoco", is_flag=True, help="Skip the MuJoCo-plant runs.")
@click.option("--no-startup", is_flag=True, help="Skip timing `nnsmc reproduce` cold and warm (about 40 s).")
@click.option("--anchors", is_flag=True,
              help="Also measure nnsmc against the anchors, as ratios (docs/PERFORMANCE.md): Pinocchio's calls, "
                   "MuJoCo's mj_step loop and mujoco.rollout, the plant's accuracy (on --robot), PyTorch's NNSMC "
                   "step, Gymnasium's Reacher and Pusher; about a minute.")
@click.option("--anchor-sections", metavar="LIST", default=None,
              help="With --anchors: comma-separated among calls, loop, accuracy, torch, gym (default: all; torch "
                   "and gym need the [bench] extra, and are skipped without it unless named here).")
@click.option("--anchor-rounds", type=click.IntRange(min=1), default=None,
              help="With --anchors: alternated rounds of each anchor (default: 3; benchmarks/anchors.py takes 7, "
                   "on three arms).")
@click.option("--baseline", type=click.Path(dir_okay=False, path_type=Path), default=None, metavar="FILE.json",
              help="With --anchors: name each ratio worse by more than 10 % than in this earlier "
                   "`nnsmc bench --anchors --out` file or benchmarks/anchors.json.")
@robot_options(DEFAULT_ROBOT)
def bench(out: Path | None, repeats: int, controllers: str | None, runs: int, no_mujoco: bool, no_startup: bool,
          anchors: bool, anchor_sections: str | None, anchor_rounds: int | None, baseline: Path | None, robot: str,
          tip: str | None, freeze: dict[str, float] | None) -> None:
    """Measure step times, whole-scenario speed on both plants, memory and start-up, and with --anchors the
    ratios against other tools (docs/PERFORMANCE.md); the controller stages and the anchors' calls, loop and
    accuracy on --robot (memory, the Gymnasium environment and start-up on the default arm)."""
    from tqdm import tqdm

    from ..studies.anchors.report import against_baseline, read_baseline
    from ..studies.anchors.run import SECTIONS, parse_sections, runnable
    from ..studies.bench import ANCHOR_ROUNDS, format_report, run_benchmarks, stages
    from ..studies.configuration import build_robot, robot_table
    from ..studies.outputs import check_file
    from ..studies.running import write_json

    names = _controller_list(controllers)
    given = [name for name, value in (("--anchor-sections", anchor_sections), ("--baseline", baseline),
                                      ("--anchor-rounds", anchor_rounds)) if value is not None]
    if given and not anchors:
        raise click.UsageError(f"{given[0]} applies to the anchors: add --anchors")
    sections, note = runnable(parse_sections(anchor_sections or ",".join(SECTIONS)),
                              asked=anchor_sections is not None) if anchors else ([], None)
    earlier = read_baseline(baseline) if baseline is not None else None
    arm = build_robot(robot_table(robot, tip, freeze))     # checked before check_file makes the folders of --out
    if out is not None:
        check_file(out)
    if note:
        click.echo(note, err=True)
    with tqdm(total=len(stages(names, startup=not no_startup, anchors=sections)), unit="stage",
              dynamic_ncols=True) as bar:
        def begin(stage: str) -> None:
            if bar.desc:                    # a stage has run before this one: it is done
                bar.update(1)
            bar.set_description(stage)
        report = run_benchmarks(repeats=repeats, controllers=names, runs=runs, mujoco=not no_mujoco,
                                startup=not no_startup, anchors=sections, anchor_rounds=anchor_rounds or ANCHOR_ROUNDS,
                                robot=arm, progress=begin)
        bar.update(1)
    if earlier is not None:
        report["anchors"]["baseline"] = against_baseline(report["anchors"], earlier, str(baseline))
    click.echo(format_report(report))
    if out is not None:
        write_json(out, report)
        click.echo(f"wrote {out}")
