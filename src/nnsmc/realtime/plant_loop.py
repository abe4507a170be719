"""The plant's process: it owns the clock. Every period Ts, at an absolute deadline on the monotonic
clock, it sends the measurement, waits for the torque until the torque deadline, applies it
(zero-order hold, clipped to the motor limits) and integrates, in the order of the in-process loop
(sim/simulation.py). The measurement is that of the state the last integration reached, so its sensors
are read before the period is due and the period's start has only the exchange to do. A measurement
is stamped with the simulated time of its state, start + k Ts on this clock (the arm advances exactly
Ts a period however late the plant woke), so the controller's measured period is the arm's. A missed
deadline holds the last torque; the watchdog stops the run.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._validation import checked, finite_float
from ..model.robot import Robot
from ..sim.plant import Plant
from ..sim.sample import Run
from ..sim.scenarios import Scenario
from ..sim.sensors import Sensor, SensorConfig
from ..sim.simulation import StopRules, prepare
from . import protocol
from .clock import now_ns, sleep_until, spin_until
from .faults import Faults
from .link import Link
from .timing import PeriodLog
from .watchdog import BRAKE_S, DEFAULT_MAX_MISSES, Watchdog, damping_gains, damping_torque

START_DELAY_NS = 20_000_000      # the first period is due this long after the loop starts


@dataclass(frozen=True)
class ClockOptions:
    """period_ns: the plant's period; deadline_fraction: the torque is due this fraction of a period
    after the period's start; watchdog_misses: consecutive misses that stop the run; brake_s: how long
    the damping law acts after a trip; spin: busy-wait for each period instead of sleeping."""

    period_ns: int
    deadline_fraction: float = 0.5
    watchdog_misses: int = DEFAULT_MAX_MISSES
    brake_s: float = BRAKE_S
    spin: bool = False

    def __post_init__(self) -> None:
        checked(self, "deadline_fraction", finite_float, low=0.0, low_inclusive=False, high=0.95)
        Watchdog(self.watchdog_misses)
        checked(self, "brake_s", finite_float, low=0.0)

    @property
    def deadline_ns(self) -> int:
        return int(round(self.deadline_fraction * self.period_ns))


@dataclass
class PlantRun:
    """What the loop produced: the record to fill a Result with (sim/sample.py's Run), the index of the
    last sample, the status (completed, aborted, watchdog, interrupted) and its message, timing."""

    run: Run
    last: int
    status: str
    message: str
    log: PeriodLog
    plant_overruns: int                # times the plant woke more than a period late and skipped ahead
    stop_code: int | None = None       # the controller's stop reason, if it stopped the run
    controller_period_ns: int | None = None


class _Exchange:
    """One period's talk over the link: send the measurement, take the matching torque by the deadline;
    replies to earlier periods that come late are logged and dropped. The measurement is written into,
    and the torque read from, frames kept for the run (protocol.Frame)."""

    def __init__(self, link: Link, log: PeriodLog, delays_ns: np.ndarray, n_joints: int, period_ns: int,
                 wait_until: Callable[[int], None] = sleep_until) -> None:
        self.link, self.log, self.delays_ns, self.period_ns = link, log, delays_ns, period_ns
        self.wait_until = wait_until          # to hold an injected delay
        self.tx = protocol.Frame(n_joints)
        self.rx = protocol.Frame(n_joints, link.capacity)
        self.stop: tuple[int, int] = (0, 0)      # the last stop message's code and period_ns

    def write(self, q: np.ndarray, qd: np.ndarray, q_ref: np.ndarray, qd_ref: np.ndarray, qdd_ref: np.ndarray) -> None:
        """Put the next measurement's values (n,) into the frame."""
        tx = self.tx
        tx.q[:], tx.qd[:], tx.q_ref[:], tx.qd_ref[:], tx.qdd_ref[:] = q, qd, q_ref, qd_ref, qdd_ref

    def __call__(self, k: int, t_sample_ns: int, send: bool, deadline_ns: int) -> int | None:
        """Send measurement k (the values last written; not if `send` is false: it is lost), stamped
        t_sample_ns (the simulated time of its state: the arm advanced Ts per period whenever the
        plant woke, so the controller's measured period must not carry the wake-up jitter), then wait
        until deadline_ns: KIND_TORQUE (the torque in self.rx.tau, until the next call), KIND_STOP
        (self.stop) or None (missed)."""
        log, tx, rx = self.log, self.tx, self.rx
        if send:
            sent = log.t_sent_ns[k] = now_ns()
            self.link.send(tx.pack(protocol.KIND_MEASUREMENT, k, t_sample_ns, sent, self.period_ns))
        while True:
            nbytes = self.link.receive_into(rx.buf, deadline_ns)
            if not nbytes:
                return None
            arrived = now_ns()
            try:
                kind, n, seq, t_received, t_sent, period, code = rx.read(nbytes)
            except protocol.ProtocolError:
                continue
            if kind == protocol.KIND_STOP:
                self.stop = (code, period)
                return kind
            if kind != protocol.KIND_TORQUE or n != rx.n_joints or seq > k or log.t_reply_ns[seq] >= 0:
                continue
            due = arrived + self.delays_ns[seq]
            if seq == k and due <= deadline_ns and self.delays_ns[k] > 0:
                self.wait_until(due)
            log.t_reply_ns[seq] = max(now_ns(), due)
            log.ctrl_received_ns[seq], log.ctrl_sent_ns[seq] = t_received, t_sent
            if seq == k:
                return kind if due <= deadline_ns else None


def run_plant(link: Link, robot: Robot, plant: Plant, scenario: Scenario, clock: ClockOptions, *,
              sensor: SensorConfig, seed: int = 0, faults: Faults = Faults(), max_tip_error_m: float,
              stop_requested: Callable[[], str | None] = lambda: None,
              on_period: Callable[[int, int], None] | None = None,
              peer_state: Callable[[], str] = lambda: "") -> PlantRun:
    """Run `scenario` on `plant` in real time against the controller at the other end of `link`.

    stop_requested() names a signal that asks the run to end (checked once a period); on_period(k, n)
    is called after each period; peer_state() describes the controller process for the watchdog's
    message. The simulated time advances Ts per period whatever the wall clock does.
    """
    ts = scenario.sample_time_s
    n = scenario.n_samples
    run = prepare(scenario, robot)
    rules = StopRules(robot, max_tip_error_m)
    rec = run.rec
    meter = Sensor(sensor, ts, seed=seed)
    log = PeriodLog.empty(n)
    log.lost[:] = faults.lost(n)
    wait_until = spin_until if clock.spin else sleep_until
    exchange = _Exchange(link, log, faults.reply_delays_ns(n), len(robot.joints), clock.period_ns, wait_until)
    dog = Watchdog(clock.watchdog_misses)
    limits = robot.torque_limits_Nm
    damping = damping_gains(limits, robot.speed_limits_rad_s)
    brake_periods = int(round(clock.brake_s / ts))
    held = np.zeros(len(robot.joints))
    status, message, stop_code, controller_period, brake_end = "completed", "", None, None, None
    warm_up(robot, plant, scenario)
    plant.reset(scenario.q0_rad, np.zeros_like(scenario.q0_rad))
    start = now_ns() + START_DELAY_NS
    origin = start                   # sample k's simulated time on this clock is origin + k Ts
    last = n - 1
    overruns = 0
    for k in range(n):
        # the simulated state of period k is known since the last integration: sense it and write the
        # measurement before the period is due, so that its start has only the exchange to do
        if k == 0 or run.plant_index[k] != run.plant_index[k - 1]:
            plant.set_payload(run.payloads[run.plant_index[k]])
        q_true, qd_true = plant.state
        rec["q"][k], rec["qd"][k] = q_true, qd_true
        reason, _ = rules.check(q_true, qd_true, run.tip_ref[k])     # acted on once the period is due
        q_meas, qd_meas = meter.measure(q_true, qd_true)
        send = brake_end is None and not log.lost[k]
        if send:
            exchange.write(q_meas, qd_meas, run.q_ref[k], run.qd_ref[k], run.qdd_ref[k])
        target = start + k * clock.period_ns
        behind = now_ns() - target
        if behind > clock.period_ns:         # the plant itself overran: keep the rhythm, not the burst
            skipped = behind // clock.period_ns
            start += skipped * clock.period_ns
            target += skipped * clock.period_ns
            overruns += 1
        log.t_target_ns[k] = target
        wait_until(target)
        log.t_sample_ns[k] = now_ns()          # when it woke (the timing record; the message carries origin + k Ts)
        if reason is not None:
            if brake_end is None:
                status, message = "aborted", f"stopped at t = {run.t[k]:.3f} s: {reason}"
            else:
                message += f"; the brake ended at t = {run.t[k]:.3f} s: {reason}"
            last = k
            break
        if brake_end is None:
            reply = exchange(k, origin + k * clock.period_ns, send, target + clock.deadline_ns)
            if reply == protocol.KIND_STOP:
                stop_code, controller_period = exchange.stop
                tau_cmd = held
            elif reply is None:
                log.missed[k] = True
                tau_cmd = held
            else:
                tau_cmd = exchange.rx.tau.copy()
            if dog.update(bool(log.missed[k])):
                brake_end = k + brake_periods
                status = "watchdog"
                message = (f"watchdog: {dog.consecutive} consecutive deadline misses, periods "
                           f"{k - dog.consecutive + 1}-{k} (t = {run.t[k]:.3f} s){peer_state()}; braked with "
                           f"the damping law for {clock.brake_s:g} s")
        if brake_end is not None:
            tau_cmd = damping_torque(damping, qd_meas)
        tau = np.clip(tau_cmd, -limits, limits)
        rec["q_meas"][k], rec["qd_meas"][k], rec["tau_cmd"][k], rec["tau"][k] = q_meas, qd_meas, tau_cmd, tau
        if not np.all(np.isfinite(tau_cmd)):
            status = "aborted"
            message, last = f"stopped at t = {run.t[k]:.3f} s: the controller returned a non-finite torque", k
            break
        if stop_code is not None:
            status, last = "interrupted", k
            message = (f"the controller stopped the run at t = {run.t[k]:.3f} s "
                       f"({STOP_REASONS.get(stop_code, f'code {stop_code}')})")
            break
        signal = stop_requested()
        if signal:
            status, message, last = "interrupted", f"{signal} at t = {run.t[k]:.3f} s ended the run", k
            break
        if k == n - 1 or (brake_end is not None and k >= brake_end):
            last = k
            break
        plant.advance(tau, ts, run.external[k])
        held = tau_cmd
        if on_period is not None:
            on_period(k + 1, n)
    return PlantRun(run, last, status, message, log.first(last + 1), overruns, stop_code, controller_period)


def warm_up(robot: Robot, plant: Plant, scenario: Scenario) -> None:
    """Run each compiled piece of a period once before the clock starts (the first call loads it)."""
    meter = Sensor(SensorConfig(), scenario.sample_time_s)
    q0 = scenario.q0_rad
    zeros = np.zeros_like(q0)
    plant.reset(q0, zeros)
    plant.advance(zeros, scenario.sample_time_s, zeros)
    StopRules(robot, 1.0).check(q0, zeros, np.zeros(3))  # a tip position (3,)
    meter.measure(q0, zeros)
    frame = protocol.Frame(len(q0))
    frame.read(len(frame.pack(protocol.KIND_MEASUREMENT, 0, 0, 0, 0)))


STOP_REASONS = {protocol.STOP_ENDED: "it ended", protocol.STOP_INTERRUPTED: "it was interrupted by a signal",
                protocol.STOP_REFUSED: "it refused the plant's period or joint count"}
