"""A rehearsal: the controller in its own process (controller_process.py) against the plant in this
one (plant_loop.py), written out as a run: the record (the format of any run), periods.npz,
timing.json and timing.png, with the same controller and scenario run in-process beside it."""

from __future__ import annotations

import json
import math
import os
import selectors
import signal
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import metrics
from ..analysis.result import Result
from ..errors import ConfigError
from ..model.robots import DEFAULT_ROBOT
from ..sim.simulation import MAX_TIP_ERROR_M, run_result
from ..studies.configuration import ExperimentConfig, Prepared, build_plant, robot_table
from ..studies.outputs import make_folder
from ..studies.running import write_json
from . import protocol, settings
from .clock import period_ns
from .controller_process import PERIODS
from .faults import Faults
from .figure import plot_timing
from .link import Link, check_transport
from .load import start_idle_poll, start_load, stop_load
from .plant_loop import ClockOptions, PlantRun, run_plant
from .shm import ShmLink
from .timing import timing_summary
from .udp import LOOPBACK, UdpLink, parse_address
from .watchdog import DEFAULT_MAX_MISSES

READY_TIMEOUT_S = 180.0         # a cold start compiles the controller's kernels
EXIT_TIMEOUT_S = 5.0
COMPARED = ("status", "ptp_peak_error_mm", "ptp_settling_time_s", "load_peak_error_mm", "steady_state_error_mm",
            "rms_error_mm")


@dataclass(frozen=True)
class RehearsalConfig:
    """One rehearsal. rate_hz sets the plant's clock and the controller's sample time (the scenario is
    sampled at it); port: the controller's UDP port (0: any free one); period: what the law's time step
    is ("measured" or "nominal"); deadline_fraction: the torque is due this fraction of a period after
    the period's start; realtime: ask for the settings of settings.py; load: busy the CPUs
    the rehearsal does not use; idle_poll: keep the rehearsal's CPU from halting between periods (load.py);
    spin: both processes busy-wait instead of sleeping, each on a CPU of its own (no SCHED_FIFO)."""

    controller: str = "cnnsmc"
    robot: str = DEFAULT_ROBOT
    tip: str | None = None                  # a robot file's tip and held joints (robot_table)
    freeze: dict[str, float] = field(default_factory=dict)
    scenario: str = "paper"
    duration_s: float | None = None
    scenario_options: dict[str, Any] = field(default_factory=dict)
    rate_hz: float = 500.0
    transport: str = "udp"
    port: int = 0
    seed: int = 0
    controller_options: dict[str, Any] = field(default_factory=dict)
    faults: Faults = field(default_factory=Faults)
    period: str = "measured"
    deadline_fraction: float = 0.5
    watchdog_misses: int = DEFAULT_MAX_MISSES
    realtime: bool = True
    load: bool = False
    idle_poll: bool = False
    spin: bool = False

    def __post_init__(self) -> None:
        check_transport(self.transport)
        if self.spin and self.idle_poll:
            raise ConfigError("--spin and --idle-poll exclude each other: a rehearsal that spins never lets its "
                              "CPUs halt")
        if self.period not in PERIODS:
            raise ConfigError(f"period must be one of {list(PERIODS)}, got {self.period!r}")
        if not 0 <= self.port <= 65535:
            raise ConfigError(f"port must be 0-65535, got {self.port}")
        if self.port and self.transport != "udp":
            raise ConfigError("a port applies to the udp transport only")

    @property
    def period_ns(self) -> int:
        return period_ns(self.rate_hz)

    def experiment(self) -> ExperimentConfig:
        scen: dict[str, Any] = {**self.scenario_options, "name": self.scenario, "sample_time_s": self.period_ns / 1e9}
        if self.duration_s is not None:
            scen["duration_s"] = self.duration_s
        return ExperimentConfig(self.controller, seed=self.seed, robot=robot_table(self.robot, self.tip, self.freeze),
                                controller_options=dict(self.controller_options), scenario=scen)


class _Signals:
    """SIGINT and SIGTERM, while installed, only note their name: the loop ends at the period's end."""

    def __init__(self) -> None:
        self.received: str | None = None

    def __call__(self) -> str | None:
        return self.received

    @contextmanager
    def installed(self) -> Iterator[None]:
        def note(signum, frame):
            self.received = self.received or signal.Signals(signum).name
        previous = {sig: signal.signal(sig, note) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)


def controller_command(config: RehearsalConfig, address: str, cpu: int | None) -> list[str]:
    """The command line of the controller's process for `config`, talking on `address`, pinned to `cpu`."""
    args = [sys.executable, "-m", "nnsmc.realtime.controller_process", "--transport", config.transport,
            "--address", address, "--robot", config.robot, "--controller", config.controller,
            "--options", json.dumps(config.controller_options), "--seed", str(config.seed),
            "--rate", repr(float(config.rate_hz)), "--period", config.period,
            "--rt" if config.realtime else "--no-rt", *(["--spin"] if config.spin else []),
            "--parent-pid", str(os.getpid())]
    if config.tip is not None:
        args += ["--tip", config.tip]
    if config.freeze:
        args += ["--freeze", ",".join(f"{joint}={value!r}" for joint, value in config.freeze.items())]
    if cpu is not None:
        args += ["--cpu", str(cpu)]
    return args


class ControllerProcess:
    """The controller's process, started for one rehearsal and always ended with it."""

    def __init__(self, config: RehearsalConfig, address: str, cpu: int | None) -> None:
        args = controller_command(config, address, cpu)
        self.ended: dict[str, Any] = {}     # its `ended {...}` line, once it has ended
        self._stderr = tempfile.TemporaryFile()
        # its own session: a Ctrl-C at the terminal reaches the plant, which stops it over the link
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=self._stderr, start_new_session=True)
        try:
            self.ready = self._wait_ready()
        except BaseException:            # a Ctrl-C while it starts must not leave it running
            self.end()
            raise

    @property
    def pid(self) -> int:
        return self.proc.pid

    def _wait_ready(self) -> dict[str, Any]:
        with selectors.DefaultSelector() as sel:
            sel.register(self.proc.stdout, selectors.EVENT_READ)
            if sel.select(READY_TIMEOUT_S):
                line = self.proc.stdout.readline().decode()
                if line.startswith("ready "):
                    return json.loads(line[len("ready "):])
        raise ConfigError(self.error_text() or "the controller process did not start")

    def error_text(self) -> str:
        self._stderr.seek(0)
        lines = self._stderr.read().decode(errors="replace").strip().splitlines()
        errors = [line.removeprefix("error: ") for line in lines if line.startswith("error: ")]
        return errors[-1] if errors else (lines[-1] if lines else "")

    def state(self) -> str:
        """'' while it runs, else how it ended (for the watchdog's message)."""
        code = self.proc.poll()
        if code is None:
            return ""
        how = f"signal {signal.Signals(-code).name}" if code < 0 else f"status {code}"
        return f"; the controller process has exited ({how})"

    def end(self) -> int:
        """Wait for it to leave (it was told to stop), else terminate, else kill; its exit code. Its
        `ended {...}` line, if it printed one, is kept in `ended`."""
        for stop in (None, self.proc.terminate, self.proc.kill):
            if stop is not None:
                stop()
            try:
                code = self.proc.wait(EXIT_TIMEOUT_S)
                break
            except subprocess.TimeoutExpired:
                continue
        for line in self.proc.stdout.read().decode(errors="replace").splitlines():
            if line.startswith("ended "):
                self.ended = json.loads(line[len("ended "):])
        self.proc.stdout.close()
        self._stderr.close()
        return code




def rehearse(config: RehearsalConfig, out: Path, *, on_period: Callable[[int, int], None] | None = None,
             on_start: Callable[[ControllerProcess], None] | None = None) -> dict[str, Any]:
    """Run the rehearsal and write its outputs into `out`; returns the content of timing.json.
    on_start(process) is called once the controller process is ready, on_period(k, n) each period."""
    prepared = Prepared(config.experiment())                 # validates robot, controller, scenario, options
    clock = ClockOptions(config.period_ns, config.deadline_fraction, config.watchdog_misses, spin=config.spin)
    scen = prepared.scenario
    plant = build_plant(prepared.plant_robot.with_payload(scen.initial_payload), prepared.config.plant,
                        scen.sample_time_s)
    cpu, controller_cpu, load_cpus = _cpus(config)
    make_folder(out)                 # every check passed; before the work, so that no run is lost to its folder
    signals = _Signals()
    load_procs = []
    # shm: the plant creates the segment the controller attaches to; udp: the controller binds first
    n_joints = len(prepared.robot.joints)
    link: Link | None = ShmLink(capacity=protocol.size(protocol.KIND_MEASUREMENT, n_joints), spin=config.spin) \
        if config.transport == "shm" else None
    controller_proc: ControllerProcess | None = None
    try:
        address = link.address if link is not None else f"{LOOPBACK}:{config.port}"
        controller_proc = ControllerProcess(config, address, controller_cpu if config.realtime else None)
        if link is None:
            link = UdpLink(LOOPBACK, 0, peer=parse_address(controller_proc.ready["address"]), spin=config.spin)
        if on_start is not None:
            on_start(controller_proc)
        if config.load:
            load_procs = start_load(load_cpus)
        granted = settings.request(cpu, enabled=config.realtime, fifo=not config.spin)
        if config.idle_poll:
            spinner, granted["idle_poll"] = start_idle_poll(cpu)
            load_procs += spinner
        try:
            with signals.installed(), settings.gc_frozen(config.realtime):
                outcome = run_plant(link, prepared.plant_robot, plant, scen, clock, sensor=prepared.sensor,
                                    seed=config.seed, faults=config.faults, max_tip_error_m=MAX_TIP_ERROR_M,
                                    stop_requested=signals, on_period=on_period, peer_state=controller_proc.state)
        finally:
            settings.release(granted)
            stop_load(load_procs)
            load_procs = []
        code = protocol.STOP_INTERRUPTED if signals() else protocol.STOP_ENDED
        link.send(protocol.encode(protocol.Stop(code, n_joints, config.period_ns)))
    finally:
        stop_load(load_procs)
        exit_code = controller_proc.end() if controller_proc is not None else None
        if link is not None:
            link.close()
    if outcome.stop_code == protocol.STOP_REFUSED:
        raise ConfigError(f"the controller's sample time {outcome.controller_period_ns / 1e6:g} ms does not "
                          f"match the plant's period {config.period_ns / 1e6:g} ms")
    return _write(config, prepared, plant, outcome, out, granted, controller_proc, exit_code)


def _cpus(config: RehearsalConfig) -> tuple[int | None, int | None, list[int]]:
    """(the plant's CPU, the controller's, the CPUs for --load): both processes on one CPU, or with
    spin each on its own (two spinning processes on one CPU would take turns by the scheduler's time
    slices), and --load on the rest; ConfigError where the CPUs are too few for spin."""
    cpu = settings.realtime_cpu() if config.realtime or config.load or config.idle_poll or config.spin else None
    if not config.spin:
        return cpu, cpu, settings.other_cpus(cpu) if config.load else []
    controller_cpu = settings.spare_cpu(cpu)
    if controller_cpu is None:
        raise ConfigError("--spin needs two CPUs, one for each process; this process may use only "
                          f"{len(settings.other_cpus(None))}")
    load_cpus = [c for c in settings.other_cpus(cpu) if c != controller_cpu] if config.load else []
    if config.load and not load_cpus:
        raise ConfigError("--load with --spin needs a third CPU: the two processes spin on the two this "
                          "process may use")
    return cpu, controller_cpu, load_cpus


def _rehearsed_result(prepared: Prepared, plant, outcome: PlantRun, config: RehearsalConfig) -> Result:
    result = run_result(prepared.plant_robot, prepared.controller.describe(), prepared.scenario, plant,
                        prepared.sensor, config.seed, outcome.run, outcome.last, outcome.message, None, "rehearsal",
                        MAX_TIP_ERROR_M)
    result.meta["status"] = outcome.status
    result.meta["plant"] = dict(prepared.config.plant)
    return result


def _compared(summary: dict[str, Any]) -> dict[str, Any]:
    return {key: summary[key] for key in COMPARED}


def run_difference(rehearsed: Result, in_process: Result) -> dict[str, float]:
    """How far two runs of the same scenario are apart, over the samples both have."""
    n = min(len(rehearsed.t), len(in_process.t))
    diff = {"samples_compared": n,
            "max_tip_error_difference_mm": float(1e3 * np.max(np.abs(rehearsed.tip_error[:n]
                                                                      - in_process.tip_error[:n]))),
            "max_joint_difference_rad": float(np.max(np.abs(rehearsed.q[:n] - in_process.q[:n])))}
    return {k: (v if not isinstance(v, float) or math.isfinite(v) else None) for k, v in diff.items()}


def _write(config: RehearsalConfig, prepared: Prepared, plant, outcome: PlantRun, out: Path,
           granted: dict[str, Any], controller_proc: ControllerProcess, exit_code: int | None) -> dict[str, Any]:
    limits = prepared.robot.torque_limits_Nm
    rehearsed = _rehearsed_result(prepared, plant, outcome, config)
    rehearsed.meta["rehearsal"] = {"transport": config.transport, "rate_hz": config.rate_hz,
                                   "period": config.period, "faults": asdict(config.faults)}
    in_process = prepared.run()
    rehearsed.save(out / f"{config.controller}.npz")
    in_process.save(out / f"{config.controller}_in_process.npz")
    outcome.log.save(out / "periods.npz")
    timing = {"rate_hz": config.rate_hz, "transport": config.transport, "status": outcome.status,
              "message": outcome.message, **timing_summary(outcome.log, config.period_ns),
              "plant_overruns": outcome.plant_overruns,
              "deadline_us": config.deadline_fraction * config.period_ns / 1e3,
              "watchdog_misses": config.watchdog_misses,
              "robot": config.robot, "controller": config.controller, "scenario": config.scenario,
              "seed": config.seed,
              "period": config.period, "faults": asdict(config.faults), "load": config.load,
              "idle_poll": config.idle_poll, "spin": config.spin,
              "realtime_settings": {"plant": granted, "controller": controller_proc.ready["settings"]},
              "controller_process": {"pid": controller_proc.pid, "exit_code": exit_code,
                                     "rejected_samples": controller_proc.ended.get("rejected_samples")},
              "metrics": {"rehearsed": _compared(metrics.summary(rehearsed, limits)),
                          "in_process": _compared(metrics.summary(in_process, limits)),
                          "difference": run_difference(rehearsed, in_process)}}
    write_json(out / "timing.json", timing)
    plot_timing(outcome.log, config.period_ns, int(round(config.deadline_fraction * config.period_ns)),
                out / "timing.png", title=f"{config.controller} over {config.transport} at {config.rate_hz:g} Hz: "
                                          f"{outcome.log.periods} periods, {outcome.status}")
    return timing


def _us(stats: dict[str, float | None]) -> str:
    return " / ".join("n/a" if stats[k] is None else f"{stats[k]:.0f}" for k in ("p50", "p99", "p999", "max"))


def format_report(timing: dict[str, Any]) -> str:
    """The printed summary of a rehearsal."""
    granted = [f"{side}: " + (", ".join(k for k, v in s.items() if v["granted"]) or "none")
               for side, s in timing["realtime_settings"].items()]
    rows = [f"{timing['controller']} on {timing['robot']}, scenario {timing['scenario']}, over {timing['transport']} "
            f"at {timing['rate_hz']:g} Hz: {timing['status']}"
            + (f" ({timing['message']})" if timing["message"] else ""),
            f"periods {timing['periods']}, deadline misses {timing['deadline_misses']} "
            f"(longest run {timing['max_consecutive_misses']}), lost packets {timing['lost_packets']}, "
            f"plant overruns {timing['plant_overruns']}",
            f"latency [us] p50 / p99 / p99.9 / max: {_us(timing['latency_us'])}",
            f"period error [us] p50 / p99 / p99.9 / max: {_us(timing['period_error_us'])}",
            f"real-time settings granted: {'; '.join(granted)}"]
    m = timing["metrics"]
    for key, label in (("ptp_peak_error_mm", "PTP peak tip error [mm]"),
                       ("steady_state_error_mm", "steady-state error [mm]"), ("rms_error_mm", "RMS tip error [mm]")):
        rehearsed, in_process = m["rehearsed"][key], m["in_process"][key]
        rows.append(f"{label}: rehearsed {_fmt(rehearsed)}, in-process {_fmt(in_process)}")
    return "\n".join(rows)


def _fmt(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.4g}"
