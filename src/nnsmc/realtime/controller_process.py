"""The controller's process: receives measurements, runs any registered controller, answers with the
torque. It speaks only the message format (protocol.py), so it runs unchanged against a robot driver
that speaks it: `python -m nnsmc.realtime.controller_process --help` (docs/REALTIME.md).

On start it builds and warms up the controller (the first call of a compiled step loads it), binds or
attaches its transport, and prints one line `ready {json}` (its address, process id and the real-time
settings granted) on standard output, and on leaving one line `ended {json}` (how it ended, and the
measurements the controller rejected as non-finite, controllers/_screen.py); bad input prints
`error: ...` on standard error, exit status 2.
SIGINT or SIGTERM sends a stop message to the plant and ends the process.
"""

from __future__ import annotations

import json
import os
import signal
import sys
from collections.abc import Callable

import click
import numpy as np

from .._click_types import robot_options
from ..controllers import Controller, make_controller
from ..errors import ConfigError, NnsmcError
from ..interrupts import die_with_parent
from ..model.robots import DEFAULT_ROBOT
from ..studies.configuration import build_robot, robot_table
from . import protocol, settings
from .clock import now_ns, period_ns
from .link import TRANSPORTS, Link, check_transport
from .shm import ShmLink
from .udp import LOOPBACK, UdpLink, parse_address

IDLE_POLL_NS = 50_000_000          # the longest a waiting controller goes without looking at its signals
PERIODS = ("measured", "nominal")


def serve(link: Link, controller: Controller, *, period: str = "measured", idle_timeout_s: float = 5.0,
          startup_timeout_s: float = 60.0, stop_requested: Callable[[], str | None] = lambda: None) -> str:
    """Answer measurements until the plant stops, a signal asks to stop, or nothing comes for
    idle_timeout_s (startup_timeout_s before the first message). Returns why it ended: "ended",
    "interrupted", "refused" or "idle".

    period "measured": the law gets the time between the plant's sample timestamps of consecutive
    measurements (a lost one makes it two periods); "nominal": its sample time.
    """
    own_ns = int(round(controller.sample_time_s * 1e9))
    frame = protocol.Frame(len(controller.robot.joints), link.capacity)
    measured = period == "measured"
    previous_sample: int | None = None
    heard = now_ns()
    spoken = False
    while True:
        if stop_requested():
            if spoken:
                link.send(frame.pack(protocol.KIND_STOP, 0, 0, 0, own_ns, protocol.STOP_INTERRUPTED))
            return "interrupted"
        nbytes = link.receive_into(frame.buf, now_ns() + IDLE_POLL_NS)
        received = now_ns()
        if not nbytes:
            if received - heard > (idle_timeout_s if spoken else startup_timeout_s) * 1e9:
                return "idle"
            continue
        try:
            kind, n_joints, seq, t_sample, _, plant_period, _ = frame.read(nbytes)
        except protocol.ProtocolError:
            continue
        heard, spoken = received, True
        if kind == protocol.KIND_STOP:
            return "ended"
        if kind != protocol.KIND_MEASUREMENT:
            continue
        if n_joints != frame.n_joints or abs(plant_period - own_ns) > 1:
            link.send(frame.pack(protocol.KIND_STOP, seq, 0, 0, own_ns, protocol.STOP_REFUSED))
            return "refused"
        if measured:
            dt_ns = t_sample - previous_sample if previous_sample is not None else own_ns
            controller.set_period((dt_ns if dt_ns > 0 else own_ns) / 1e9)
        previous_sample = t_sample
        frame.tau[:] = controller.step(frame.q, frame.qd, frame.q_ref, frame.qd_ref, frame.qdd_ref)
        link.send(frame.pack(protocol.KIND_TORQUE, seq, received, now_ns(), own_ns))


def warm_up(controller: Controller) -> None:
    """One step and a reset: a compiled step is loaded (or compiled) now, not in the first period."""
    n = len(controller.robot.joints)
    zeros = np.zeros(n)
    controller.step(zeros, zeros, zeros, zeros, zeros)
    controller.reset()
    frame = protocol.Frame(n)
    frame.read(len(frame.pack(protocol.KIND_TORQUE, 0, 0, 0, 0)))


def open_link(transport: str, address: str | None, *, spin: bool = False) -> Link:
    """The controller's end: UDP bound to HOST:PORT (default: any free port on the loopback address),
    or the shared-memory segment named `address`; spin: it busy-polls for measurements (link.py)."""
    if check_transport(transport) == "udp":
        host, port = parse_address(address) if address else (LOOPBACK, 0)
        return UdpLink(host, port, spin=spin)
    if not address:
        raise ConfigError("the shm transport needs the segment's name (--address)")
    return ShmLink(address, spin=spin)


class _Signals:
    """Remembers the first SIGINT or SIGTERM instead of dying at once."""

    def __init__(self) -> None:
        self.received: str | None = None
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._note)

    def _note(self, signum, frame) -> None:
        self.received = self.received or signal.Signals(signum).name

    def __call__(self) -> str | None:
        return self.received


@click.command()
@click.option("--transport", default="udp", show_default=True, help=f"One of {', '.join(TRANSPORTS)}.")
@click.option("--address", default=None, help="udp: HOST:PORT to bind (default 127.0.0.1, any free port); "
              "shm: the segment's name.")
@robot_options(DEFAULT_ROBOT)
@click.option("--controller", "controller_name", default="cnnsmc", show_default=True, help="A registered controller.")
@click.option("--options", default="{}", help="The controller's options as a JSON object.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True, help="The controller's seed.")
@click.option("--rate", type=float, default=500.0, show_default=True, help="The controller's sample rate, Hz.")
@click.option("--period", type=click.Choice(PERIODS), default="measured", show_default=True,
              help="The time step the law uses: the measured period, or the nominal sample time.")
@click.option("--idle-timeout", type=float, default=5.0, show_default=True,
              help="End after this many seconds without a message (12 times as long before the first).")
@click.option("--rt/--no-rt", default=True, show_default=True,
              help="Ask for CPU pinning, SCHED_FIFO, locked memory, a fine timer slack, no garbage collection.")
@click.option("--cpu", type=int, default=None, help="The CPU to pin to (default: the highest allowed).")
@click.option("--spin", is_flag=True, help="Busy-poll for measurements instead of sleeping (the CPU stays busy; "
              "SCHED_FIFO is not asked).")
@click.option("--parent-pid", type=int, default=None, help="End when this process, which started this one, ends.")
def main(transport: str, address: str | None, robot: str, tip: str | None, freeze: dict[str, float] | None,
         controller_name: str, options: str, seed: int, rate: float,
         period: str, idle_timeout: float, rt: bool, cpu: int | None, spin: bool, parent_pid: int | None) -> None:
    """Serve a controller to a plant or robot driver that speaks the nnsmc message format."""
    if parent_pid is not None:
        die_with_parent(parent_pid)
    signals = _Signals()
    try:
        opts = json.loads(options)
        if not isinstance(opts, dict):
            raise ConfigError(f"--options must be a JSON object, got {options!r}")
        controller = make_controller(controller_name, build_robot(robot_table(robot, tip, freeze)), seed,
                                     sample_time_s=period_ns(rate) / 1e9, **opts)
        warm_up(controller)
        link = open_link(transport, address, spin=spin)
    except (NnsmcError, json.JSONDecodeError) as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(2)
    with link:
        granted = settings.request(cpu if cpu is not None else settings.realtime_cpu(), enabled=rt, fifo=not spin)
        click.echo("ready " + json.dumps({"address": link.address, "pid": os.getpid(), "settings": granted}))
        sys.stdout.flush()
        with settings.gc_frozen(rt):
            outcome = serve(link, controller, period=period, idle_timeout_s=idle_timeout,
                            startup_timeout_s=12 * idle_timeout, stop_requested=signals)
    click.echo("ended " + json.dumps({"outcome": outcome, "rejected_samples": controller.rejected_samples}))
    if outcome == "refused":
        click.echo("error: the plant's period or joint count does not match this controller "
                   f"({1e3 * controller.sample_time_s:g} ms)", err=True)
        sys.exit(2)


if __name__ == "__main__":  # pragma: no cover
    main()
