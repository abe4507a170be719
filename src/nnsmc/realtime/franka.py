"""A Franka FR3 driven through libfranka (pylibfranka): any registered controller in libfranka's
1 kHz torque loop, on the robot's own clock, written out as any run is (docs/FRANKA.md).

Each period: readOnce gives the robot's state; the sample index is the robot's time since the first
state (RobotState.time, 1 ms a period; a period the robot skipped advances it by two), so the
reference, the payload schedule, the law's measured period and the velocity estimate's difference
follow the robot's clock, never the wall. The controller sees what it sees everywhere
(controllers/base.py): the measured q, a velocity estimated from it (sim/sensors.py) over the period
measured and the scenario's reference.

Gravity: libfranka adds the robot's own gravity compensation to every torque command. The controller
is therefore built on the nominal model with gravity removed (`compensated_arm`: the arm as the
command sees it), so a law with a model term (PD, CTC, SMC, adaptive) adds no gravity of its own;
the neural-network laws have no gravity term and learn what the compensation leaves (a payload's
weight: libfranka compensates only the load it is told of, and this driver tells it none). The
default-gain rule uses the inertia alone (controllers/gain_rule.py), so the gains are the same.

Guards, each period before the torque is sent: the stop rules of the simulation (state finite,
joints inside their position limits, tip error below MAX_TIP_ERROR_M), joint speeds below the arm's
limits; the torque is clipped to the FR3's torque limits and its change to TORQUE_RATE_NM_S, and a
controller whose command the limits changed is told the torque sent (Controller.set_applied_torque:
a learned law learns from it, not from the torque it asked for). Every end (the scenario's, a
guard's, SIGINT or SIGTERM, an error) sends a last zero torque with motion_finished, so the robot is
left holding still; libfranka's errors end the run with a status.
"""

from __future__ import annotations

import signal
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import write_file
from ..analysis import metrics
from ..analysis.plotting import FigureQueue, FigureStyle, plot_joints, plot_tip_error, plot_tip_error_multiples
from ..analysis.report_page import write_report_page
from ..analysis.result import Result
from ..controllers import make_controller
from ..errors import ConfigError
from ..model.robot import Robot
from ..model.robots import builtin_robot
from ..sim.mujoco_plant import MuJoCoPlant
from ..sim.sensors import Sensor, SensorConfig
from ..sim.simulation import MAX_TIP_ERROR_M, StopRules, prepare, run_result, simulate
from ..studies.outputs import claim_folder
from ..studies.running import write_json
from ..studies.summaries import payload_line, summary_markdown
from .franka_config import DriveConfig
from .franka_plant import CompensatedPlant
from .franka_sim import PERIOD_S, fr3_scenario
from .rehearsal import run_difference
from .timing import percentiles_us

ROBOT = "fr3"
START_TOLERANCE_RAD = 0.05       # the robot must stand this close to the scenario's first pose
RECOVER = "the robot stays in its error state until recovered: the next drive with --recover does that"


def compensated_arm(robot: Robot) -> Robot:
    """The arm as a gravity-compensated torque command sees it: the same model without gravity."""
    return replace(robot, gravity_m_s2=0.0)


def _libfranka():
    try:
        import pylibfranka
    except ImportError as exc:
        raise ConfigError(f"driving a Franka needs the franka extra (pip install 'nnsmc[franka]'): {exc}") from None
    return pylibfranka


def _errors(franka) -> tuple[type[Exception], ...]:
    """libfranka's exceptions: FrankaException and the RuntimeErrors (network, control, command,
    real-time, invalid operation) pylibfranka raises beside it."""
    return (franka.FrankaException, franka.NetworkException, franka.ControlException, franka.CommandException,
            franka.RealtimeException, franka.InvalidOperationException)


@contextmanager
def _signals_noted() -> Iterator[Callable[[], str | None]]:
    received: list[str] = []

    def note(signum, frame):
        received.append(signal.Signals(signum).name)
    previous = {sig: signal.signal(sig, note) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield lambda: received[0] if received else None
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@dataclass
class _Periods:
    """Per period: the robot's time, the wall-clock cost (ns) of readOnce, of this process's compute
    (the sensor model, the guards, the controller's step and the limits, from readOnce's return to
    writeOnce's call), of the controller's step alone and of writeOnce, and the robot's
    control_command_success_rate."""

    robot_ns: list[int] = field(default_factory=list)
    read_ns: list[int] = field(default_factory=list)
    compute_ns: list[int] = field(default_factory=list)
    step_ns: list[int] = field(default_factory=list)
    write_ns: list[int] = field(default_factory=list)
    success: list[float] = field(default_factory=list)

    def summary(self, wall_s: float) -> dict[str, Any]:
        robot = np.asarray(self.robot_ns, dtype=np.int64)
        steps = np.diff(robot) // 1_000_000 if len(robot) > 1 else np.zeros(0, np.int64)
        span_s = float((robot[-1] - robot[0]) / 1e9) if len(robot) > 1 else 0.0
        lost = int(np.sum(np.maximum(steps - 1, 0)))
        return {"periods": len(robot),
                "robot_time_s": span_s,
                "wall_time_s": wall_s,
                "real_time_factor": span_s / wall_s if wall_s > 0 else None,
                "robot_period_us": percentiles_us(np.diff(robot)),
                "lost_periods": lost,
                "late_periods": int(np.sum(steps > 1)),
                "compute_us": percentiles_us(np.asarray(self.compute_ns)),
                "controller_step_us": percentiles_us(np.asarray(self.step_ns)),
                "libfranka_read_us": percentiles_us(np.asarray(self.read_ns)),
                "libfranka_write_us": percentiles_us(np.asarray(self.write_ns)),
                "commanded_fraction": {
                    "value": len(robot) / (len(robot) + lost) if len(robot) else None,
                    "periods_commanded": len(robot), "periods_elapsed": len(robot) + lost,
                    "counted_by": "this driver: the periods that got a fresh command over the periods of the "
                                  "robot's clock (RobotState.time)"},
                "control_command_success_rate": {
                    "min": min(self.success, default=None), "last": self.success[-1] if self.success else None,
                    "reported_by": "the robot, in its RobotState (libfranka's figure; franky-sim's is 1.0 "
                                   "whatever happens)"}}


def drive(config: DriveConfig, out: Path, *, force: bool = False,
          on_period: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Drive the robot at config.host through the scenario and write the record into `out`; returns
    timing.json's content. ConfigError (one line) for bad input or a robot that cannot be reached."""
    franka = _libfranka()
    scen = fr3_scenario(config.scenario, config.duration_s, **config.scenario_options)
    true_arm = builtin_robot(ROBOT)
    nominal = compensated_arm(true_arm)
    controller = _controller(config, nominal)
    sensor_config = SensorConfig()
    try:
        robot = franka.Robot(config.host, franka.RealtimeConfig.kEnforce if config.realtime
                             else franka.RealtimeConfig.kIgnore)
        if config.recover:
            robot.automatic_error_recovery()
        start = np.array(robot.read_once().q)
    except _errors(franka) as exc:      # network, protocol, incompatible version, real-time
        raise ConfigError(f"cannot use the robot at {config.host}: {type(exc).__name__}: {exc}") from None
    if np.max(np.abs(start - scen.q0_rad)) > START_TOLERANCE_RAD:
        raise ConfigError(f"the robot stands at q = {np.round(start, 3).tolist()} rad, the scenario starts at "
                          f"{np.round(scen.q0_rad, 3).tolist()} rad: move it there first (within "
                          f"{START_TOLERANCE_RAD} rad)")
    claim_folder(out, force=force)      # the robot answered: every check passed
    run = prepare(scen, true_arm)
    outcome = _loop(franka, robot, controller, nominal, scen, run, sensor_config, config.seed,
                    config.torque_rate_Nm_s, on_period)
    return _write(config, out, scen, true_arm, controller, run, sensor_config, outcome)


def _controller(config: DriveConfig, nominal: Robot):
    """The drive's controller on the nominal model, from config.state if given (load_state)."""
    controller = make_controller(config.controller, nominal, seed=config.seed, sample_time_s=PERIOD_S,
                                 **config.controller_options)
    if config.state is not None:
        controller.load_state(config.state)
    return controller


def simulated_drive(config: DriveConfig, scen, true_arm: Robot, sensor_config: SensorConfig) -> tuple[Result, Any]:
    """The same controller, seed and scenario on nnsmc's own simulation of the FR3 as the driver
    commands it (MuJoCo, gravity compensated by the arm's model, the driver's rate limit): the run and
    the controller as it left it (its learned state: a warm start for a drive)."""
    twin = _controller(config, compensated_arm(true_arm))
    plant = CompensatedPlant(MuJoCoPlant(true_arm.with_payload(scen.initial_payload), sample_time_s=PERIOD_S),
                             true_arm, config.torque_rate_Nm_s, told=twin.set_applied_torque)
    return simulate(true_arm, twin, scen, plant=plant, sensor=sensor_config, seed=config.seed, engine="python"), twin


@dataclass
class _Outcome:
    last: int
    status: str
    message: str
    periods: _Periods
    wall_s: float


def _loop(franka, robot, controller, nominal: Robot, scen, run, sensor_config: SensorConfig, seed: int,
          torque_rate_Nm_s: float | None, on_period) -> _Outcome:
    n, ts = scen.n_samples, scen.sample_time_s
    rec = run.rec
    meter = Sensor(sensor_config, ts, seed=seed)
    rules = StopRules(nominal, MAX_TIP_ERROR_M)
    limits, speed = nominal.torque_limits_Nm, nominal.speed_limits_rad_s
    rate = np.inf if torque_rate_Nm_s is None else torque_rate_Nm_s * ts
    periods = _Periods()
    status, message, k, last_tau = "completed", "", -1, np.zeros(nominal.n_joints)
    zeros = np.zeros(nominal.n_joints)
    controller.step(zeros, zeros, zeros, zeros, zeros)  # each compiled piece runs once now (loaded), not in period 0
    controller.reset()
    meter.measure(scen.q0_rad, zeros)
    meter.reset()
    rules.check(scen.q0_rad, zeros, run.tip_ref[0])
    wall0 = time.perf_counter()
    active = None
    with _signals_noted() as stop_requested:
        try:
            active = robot.start_torque_control()
            t0_ns, previous_ns = None, None
            while True:
                a = time.perf_counter_ns()
                state, _ = active.readOnce()
                b = time.perf_counter_ns()
                robot_ns = int(round(state.time.to_sec() * 1e9))
                t0_ns = robot_ns if t0_ns is None else t0_ns
                k_new = min(int(round((robot_ns - t0_ns) / 1e6)), n - 1)
                q, qd = np.array(state.q), np.array(state.dq)
                for j in range(k + 1, k_new):     # periods the robot's clock skipped: it held the last command
                    rec["q"][j], rec["qd"][j] = q, qd
                    for name in ("q_meas", "qd_meas", "tau_cmd", "tau"):
                        rec[name][j] = rec[name][k]
                rec["q"][k_new], rec["qd"][k_new] = q, qd
                k = k_new
                reason, _ = rules.check(q, qd, run.tip_ref[k])
                if reason is None and np.any(np.abs(qd) > speed):
                    j = int(np.argmax(np.abs(qd) / speed))
                    reason = f"joint {j + 1} exceeded its speed limit {speed[j]:g} rad/s (qd = {qd[j]:.3f} rad/s)"
                signal_name = stop_requested()
                if reason is not None or signal_name is not None:
                    status = "aborted" if reason is not None else "interrupted"
                    message = f"stopped at t = {run.t[k]:.3f} s: {reason}" if reason is not None else \
                        f"{signal_name} at t = {run.t[k]:.3f} s ended the run"
                    break
                period_s = ts if previous_ns is None else max(robot_ns - previous_ns, 1_000_000) / 1e9
                q_meas, qd_meas = meter.measure(q, qd, period_s)      # a skipped period: q moved over two
                controller.set_period(period_s)
                previous_ns = robot_ns
                s = time.perf_counter_ns()
                tau_cmd = controller.step(q_meas, qd_meas, run.q_ref[k], run.qd_ref[k], run.qdd_ref[k])
                step_ns = time.perf_counter_ns() - s
                tau = np.clip(np.clip(tau_cmd, last_tau - rate, last_tau + rate), -limits, limits)
                if not np.all(np.isfinite(tau)):
                    status, message = "aborted", f"stopped at t = {run.t[k]:.3f} s: the controller returned a " \
                                                 f"non-finite torque"
                    break
                if np.any(tau != tau_cmd):        # the limits held it back: the law learns from what is sent
                    s = time.perf_counter_ns()
                    controller.set_applied_torque(tau)
                    step_ns += time.perf_counter_ns() - s
                periods.step_ns.append(step_ns)
                c = time.perf_counter_ns()
                command = franka.Torques(tau.tolist())
                finished = k == n - 1
                command.motion_finished = finished
                active.writeOnce(command)
                d = time.perf_counter_ns()
                rec["q_meas"][k], rec["qd_meas"][k], rec["tau_cmd"][k], rec["tau"][k] = q_meas, qd_meas, tau_cmd, tau
                last_tau = tau
                periods.robot_ns.append(robot_ns)
                periods.read_ns.append(b - a)
                periods.compute_ns.append(c - b)
                periods.write_ns.append(d - c)
                periods.success.append(float(state.control_command_success_rate))
                if on_period is not None:
                    on_period(k + 1, n)
                if finished:
                    active = None
                    break
        except franka.ControlException as exc:       # a reflex or the robot's own limits
            status, message, active = "robot_error", f"libfranka: {exc} ({RECOVER})", None
        except franka.NetworkException as exc:       # the robot stopped answering
            status, message, active = "communication_error", f"libfranka: {exc}", None
        except _errors(franka) as exc:
            status, message, active = "robot_error", f"libfranka: {type(exc).__name__}: {exc} ({RECOVER})", None
        finally:
            if active is not None:
                _finish(franka, active, nominal.n_joints)
    return _Outcome(max(k, 0), status, message, periods, time.perf_counter() - wall0)


def _finish(franka, active, n_joints: int) -> None:
    """End the motion cleanly: a zero torque (the robot's gravity compensation holds the arm) with
    motion_finished, after which the robot holds its pose."""
    try:
        active.readOnce()
        command = franka.Torques([0.0] * n_joints)
        command.motion_finished = True
        active.writeOnce(command)
    except _errors(franka):
        pass                           # the robot has already ended the motion (it holds or has stopped)


def _write(config: DriveConfig, out: Path, scen, true_arm: Robot, controller, run, sensor_config,
           outcome: _Outcome) -> dict[str, Any]:
    result = run_result(true_arm, controller.describe(), scen, None, sensor_config, config.seed, run, outcome.last,
                        outcome.message, None, "libfranka", MAX_TIP_ERROR_M,
                        rejected_samples=controller.rejected_samples)
    result.meta["status"] = outcome.status
    result.meta["plant"] = {"name": "franka", "host": config.host}
    result.meta["franka"] = {"host": config.host, "loopback": config.loopback, "realtime": config.realtime,
                             "gravity": "compensated by the robot; the controller's nominal model has none"}
    result.save(out / f"{config.controller}.npz")
    if controller.learned:               # what it learned: the next drive's warm start (--state)
        controller.save_state(out / f"{config.controller}_state.npz")
    limits = true_arm.torque_limits_Nm
    entry = metrics.summary(result, limits)
    entry["config"] = {"seed": config.seed, "robot": ROBOT, "host": config.host, "controller": controller.describe(),
                       "torque_rate_Nm_s": config.torque_rate_Nm_s,
                       "scenario": {"name": config.scenario, "duration_s": config.duration_s,
                                    **config.scenario_options}, "sensor": vars(sensor_config)}
    summary = {"scenario": scen.name, "robot": ROBOT, "plant": "franka", "phases": [vars(p) for p in scen.phases],
               "paper_experiment": False, "payload": payload_line(scen), "controllers": {config.controller: entry}}
    write_json(out / "summary.json", summary)
    timing = {"host": config.host, "controller": config.controller, "scenario": scen.name, "status": outcome.status,
              "message": outcome.message, **outcome.periods.summary(outcome.wall_s),
              "period_s": PERIOD_S, "metrics": {k: entry.get(k) for k in
                                                ("status", "ptp_peak_error_mm", "steady_state_error_mm",
                                                 "rms_error_mm")}}
    timing["rest_errors_mm"] = rest_errors_mm(result)
    results = {"through libfranka (franky-sim)": result}
    if config.compare:
        twin, _ = simulated_drive(config, scen, true_arm, sensor_config)
        twin.save(out / f"{config.controller}_simulated.npz")
        results["nnsmc's simulation of the FR3"] = twin
        timing["simulated"] = {"status": twin.meta["status"], "message": twin.meta["message"],
                               "rest_errors_mm": rest_errors_mm(twin), **run_difference(result, twin)}
    write_json(out / "timing.json", timing)
    write_file(out / "summary.md", summary_markdown(summary))
    with FigureQueue(FigureStyle()) as figures:
        figures.write(out, f"{config.controller}_tip_error", plot_tip_error, result)
        figures.write(out, f"{config.controller}_joints", plot_joints, result, torque_limits_Nm=limits)
        if len(results) > 1:
            figures.write(out, f"{config.controller}_sim_to_sim", plot_tip_error_multiples, results, columns=1)
    write_report_page(out, title=f"nnsmc: {config.controller} on the FR3 at {config.host}, scenario {scen.name}",
                      reports=[out / "summary.md"], figures=figures.written,
                      configuration={config.controller: entry["config"]})
    return timing


def rest_errors_mm(result: Result) -> list[float]:
    """The tip error at the end of each phase (the sample before the next payload change, and the
    last), mm: where the arm should be at rest."""
    t = result.t
    ends = [c["time_s"] for c in result.meta["scenario"]["payload_changes"]] + [t[-1] + result.meta["sample_time_s"]]
    return [float(1e3 * result.tip_error[max(np.searchsorted(t, e - 1e-9) - 1, 0)]) for e in ends if e <= t[-1] + 1e-3]


def format_report(timing: dict[str, Any]) -> str:
    """The printed summary of a drive."""
    us = lambda s: "n/a" if s["p50"] is None else f"{s['p50']:.0f} / {s['p99']:.0f} / {s['max']:.0f}"  # noqa: E731
    m = timing["metrics"]
    rate = timing["control_command_success_rate"]
    return "\n".join([
        f"{timing['controller']} on the FR3 at {timing['host']}, scenario {timing['scenario']}: {timing['status']}"
        + (f" ({timing['message']})" if timing["message"] else ""),
        f"periods {timing['periods']} over {timing['robot_time_s']:.3f} s of robot time in "
        f"{timing['wall_time_s']:.2f} s, "
        f"lost {timing['lost_periods']}: commanded {_fraction(timing['commanded_fraction']['value'])} of the robot's "
        f"periods (this driver's count); the robot's control_command_success_rate min {rate['min']}",
        f"[us] p50 / p99 / max: controller step {us(timing['controller_step_us'])}, compute in all "
        f"{us(timing['compute_us'])}; libfranka readOnce {us(timing['libfranka_read_us'])}, writeOnce "
        f"{us(timing['libfranka_write_us'])}",
        f"PTP peak tip error {m['ptp_peak_error_mm']:.4g} mm, steady-state {m['steady_state_error_mm']:.4g} mm, "
        f"rest per phase [mm]: {_mm(timing['rest_errors_mm'])}",
        *([] if "simulated" not in timing else [
            f"nnsmc's simulation of the FR3: {timing['simulated']['status']}, rest per phase [mm]: "
            f"{_mm(timing['simulated']['rest_errors_mm'])}; tip errors differ by at most "
            f"{_mm([timing['simulated']['max_tip_error_difference_mm']])} mm"])])


def _fraction(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.4f}"


def _mm(values: list[float]) -> str:
    return ", ".join("n/a" if e is None else f"{e:.4g}" for e in values)
