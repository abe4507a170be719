"""The commands that run experiments: demo, reproduce, compare, run (an experiment file)."""

from __future__ import annotations

from pathlib import Path

import click

from .._click_types import robot_options
from ..model.robots import DEFAULT_ROBOT
from .options import (
    _controller_list,
    _default_out,
    _figure_options,
    _paper_options,
    _paper_table,
    _parse_mismatch,
    _plant_options,
    _ProgressBar,
    _robot_given,
    _style,
    _takes_preset,
)


def _run_with_progress(configs, out: Path, style, force: bool) -> dict:
    """run_experiments under a progress bar; the summary."""
    from ..studies.configuration import Prepared
    from ..studies.running import run_experiments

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


@click.command()
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Output folder (default: results/demo-TIMESTAMP).")
@click.option("--duration", type=float, default=None, help="Simulated seconds (default: the scenario's).")
@_figure_options
@click.option("--force", is_flag=True, help="Replace an earlier nnsmc output in a non-empty --out.")
def demo(out: Path | None, duration: float | None, figure_format: str, dpi: int, force: bool) -> None:
    """PD control through a PTP move to 1 rad on all joints and a payload step; writes a plot."""
    from ..studies.configuration import demo_config
    from ..studies.summaries import demo_report

    out = out if out is not None else _default_out("demo")
    click.echo(demo_report(_run_with_progress([demo_config(duration)], out, _style(figure_format, dpi), force)))
    click.echo(f"wrote {out}")


@click.command()
@click.option("--controllers", default="cnnsmc,dnnsmc,scnnsmc,sdnnsmc", show_default=True,
              help="Comma-separated controller names.")
@_paper_options
@click.option("--preset", type=click.Choice(["tuned", "paper", "paper-si"]), default="tuned", show_default=True,
              help="Gain preset of the neural-network controllers (docs/CONTROLLERS.md).")
@robot_options(DEFAULT_ROBOT)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the initial weights (and sensor noise).")
@_plant_options
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Output folder (default: results/reproduce-TIMESTAMP).")
@_figure_options
@click.option("--force", is_flag=True, help="Replace an earlier nnsmc output in a non-empty --out.")
def reproduce(controllers: str, duration: float | None, n_changes: int | None, payload_kg: float | None, preset: str,
              robot: str, tip: str | None,
              freeze: dict[str, float] | None, seed: int, plant: str, mismatch: str, out: Path | None,
              figure_format: str, dpi: int, force: bool) -> None:
    """Run the paper's experiment (scenario `paper`) with each controller and compare with the paper."""
    from ..controllers.nnsmc import NNSMCOptions
    from ..studies.configuration import ExperimentConfig, robot_table

    names = _controller_list(controllers)
    scen = _paper_table(duration, n_changes, payload_kg)
    plant_spec = {"name": plant, **_parse_mismatch(mismatch)}
    arm = robot_table(robot, tip, freeze)
    configs = [ExperimentConfig(n, seed=seed, robot=arm, scenario=scen, plant=plant_spec,
                                controller_options={"preset": preset} if _takes_preset(n, NNSMCOptions) else {})
               for n in names]
    _run_and_report(configs, out if out is not None else _default_out("reproduce"), _style(figure_format, dpi), force)


@click.command()
@click.option("--controllers", default=None, help="Comma-separated controller names (default: all registered).")
@_plant_options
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
    from ..controllers import controller_names
    from ..sim.scenarios import scenario
    from ..studies.configuration import build_robot, robot_table
    from ..studies.running import COMPARE_SCENARIOS, run_comparison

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


@click.command()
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

    from ..studies.configuration import ExperimentConfig, robot_table

    other_arm = _robot_given(robot, tip, freeze, "the file's [robot]")
    experiment = ExperimentConfig.from_toml(config)
    if other_arm:
        experiment = replace(experiment, robot=robot_table(robot, tip, freeze))
    _run_and_report([experiment], out if out is not None else _default_out("run"), _style(figure_format, dpi), force)
