"""The commands that run a controller beside a clock of its own: rehearse, and drive franka (a real
robot's interface, docs/FRANKA.md)."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from .._click_types import robot_options
from ..errors import ConfigError
from ..model.robots import DEFAULT_ROBOT
from .options import _default_out


def _run_on_the_clock(run, out: Path, format_report, announce=None) -> None:
    """run(periods) under a bar of periods, told periods(done, total), that appears with the first period
    (after every check passed; announce(total) is printed first); then the report, and exit status 130
    if the run was interrupted."""
    bars: list = []

    def periods(done: int, total: int) -> None:
        if not bars:
            from tqdm import tqdm

            if announce is not None:
                click.echo(announce(total), err=True)
            bars.append(tqdm(total=total, unit="period", unit_scale=True, dynamic_ncols=True, mininterval=0.5))
        if done % 250 == 1 or done == total:
            bars[0].update(done - bars[0].n)

    try:
        timing = run(periods)
    finally:
        for bar in bars:
            bar.close()
    click.echo(format_report(timing))
    click.echo(f"wrote {out}")
    if timing["status"] == "interrupted":
        sys.exit(130)


@click.command()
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
def rehearse(robot: str, tip: str | None, freeze: dict[str, float] | None, controller: str, scenario: str,
             rate: float, transport: str, duration: float | None, delay_us: float,
             jitter_us: float, loss: float, seed: int, period: str, watchdog_misses: int, port: int, load: bool,
             idle_poll: bool, spin: bool, no_rt: bool, out: Path | None) -> None:
    """The controller in its own process, at the plant's clock, over a real link (docs/REALTIME.md)."""

    from ..realtime.faults import Faults
    from ..realtime.rehearsal import RehearsalConfig, format_report
    from ..realtime.rehearsal import rehearse as run_rehearsal

    config = RehearsalConfig(controller=controller, robot=robot, tip=tip, freeze=freeze or {}, scenario=scenario,
                             duration_s=duration, rate_hz=rate, transport=transport, port=port, seed=seed,
                             period=period,
                             faults=Faults(delay_us=delay_us, jitter_us=jitter_us, loss=loss, seed=seed),
                             watchdog_misses=watchdog_misses, realtime=not no_rt, load=load,
                             idle_poll=idle_poll, spin=spin)
    out = out if out is not None else _default_out("rehearse")
    _run_on_the_clock(lambda periods: run_rehearsal(config, out, on_period=lambda k, n: periods(k + 1, n)),
                      out, format_report,
                      announce=lambda n: f"the clock runs: {n} periods at {rate:g} Hz; Ctrl-C ends the run with "
                                         f"everything written")


@click.group()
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
           torque_rate: float, state: Path | None, recover: bool, realtime: bool, sim_record: Path | None, yes: bool,
           out: Path | None,
           force: bool) -> None:
    """A Franka FR3 through libfranka: any controller in its 1 kHz torque loop (docs/FRANKA.md)."""
    import json

    from ..realtime.franka import DriveConfig, format_report
    from ..realtime.franka import drive as run_drive
    from ..realtime.franka_safety import check_real_robot, confirm_real_robot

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
    _run_on_the_clock(lambda periods: run_drive(config, out, force=force, on_period=periods), out, format_report)
