"""The closed loop: sensor -> controller -> torque clip (zero-order hold) -> plant, at Ts.

At each sample k (t_k = k Ts): scheduled events at or before t_k take effect, the sensor turns the
true state into (q_meas, qd_est), the controller returns tau_cmd, the motors apply
clip(tau_cmd, +-limit) plus any disturbance, held constant while the plant integrates to t_k+1.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from ._validation import positive_float
from .controllers.base import Controller
from .errors import ConfigError
from .kinematics import _tip_position
from .plant import AnalyticPlant, Plant
from .result import Result
from .robot import Robot
from .scenarios import Scenario
from .sensors import Sensor, SensorConfig

ProgressCallback = Callable[[int, int], None]


def _check_state(robot: Robot, q: np.ndarray, qd: np.ndarray) -> str | None:
    """Why the run must stop (non-finite state, joint limit left), or None."""
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
        return "the state became non-finite"
    limits = robot.position_limits_rad
    outside = np.nonzero((q < limits[:, 0]) | (q > limits[:, 1]))[0]
    if outside.size:
        j = int(outside[0])
        return (f"joint {j + 1} left its position limits [{limits[j, 0]}, {limits[j, 1]}] rad "
                f"(q = {q[j]:.4f} rad)")
    return None


MAX_TIP_ERROR_M = 0.25


def simulate(robot: Robot, controller: Controller, scenario: Scenario, *, plant: Plant | None = None,
             sensor: SensorConfig | None = None, seed: int = 0, max_tip_error_m: float = MAX_TIP_ERROR_M,
             progress: ProgressCallback | None = None) -> Result:
    """Run `controller` on the plant (default: AnalyticPlant(robot)) through `scenario`.

    `robot` is the true arm; the controller only gets what the sensor measures. A run whose state
    turns non-finite, leaves the joint limits, or whose tip error exceeds max_tip_error_m (the run
    has diverged) stops there: the record is kept up to that sample and meta["status"] is "aborted"
    with the reason in meta["message"].
    """
    max_tip_error_m = positive_float("max_tip_error_m", max_tip_error_m)
    ts = scenario.sample_time_s
    if abs(controller.sample_time_s - ts) > 1e-12:
        raise ConfigError(f"controller sampling time {controller.sample_time_s} s differs from the "
                          f"scenario's {ts} s")
    plant = plant if plant is not None else AnalyticPlant(robot.with_payload(scenario.initial_payload))
    sensor_config = sensor if sensor is not None else SensorConfig()
    meter = Sensor(sensor_config, ts, seed=seed)
    n = scenario.n_samples
    t = np.arange(n) * ts
    q_ref, qd_ref, qdd_ref = scenario.trajectory.sample(t)
    rec = {name: np.full((n, 3), np.nan) for name in ("q", "qd", "q_meas", "qd_meas", "tau_cmd", "tau")}
    payload_kg = np.full(n, np.nan)
    step_ns = np.zeros(n, dtype=np.int64)
    limits = robot.torque_limits_Nm
    changes = list(scenario.payload_changes)
    disturbances = scenario.disturbances

    controller.reset()
    plant.reset(scenario.q0_rad, np.zeros(3))
    plant.set_payload(scenario.initial_payload)
    status, message, last = "completed", "", n - 1
    for k in range(n):
        while changes and changes[0].time_s <= t[k] + 1e-9:
            plant.set_payload(changes.pop(0).payload)
        q_true, qd_true = plant.state
        rec["q"][k], rec["qd"][k] = q_true, qd_true
        payload_kg[k] = plant.robot.payload.mass_kg
        reason = _check_state(robot, q_true, qd_true)
        if reason is None:
            a = robot.arrays
            error = np.linalg.norm(_tip_position(a.joint_pos, a.joint_axis, a.tip, q_true)
                                   - _tip_position(a.joint_pos, a.joint_axis, a.tip, q_ref[k]))
            if error > max_tip_error_m:
                reason = f"the tip error {error * 1e3:.1f} mm exceeds {max_tip_error_m * 1e3:.1f} mm (diverged)"
        if reason is not None:
            status, message, last = "aborted", f"stopped at t = {t[k]:.3f} s: {reason}", k
            break
        q_meas, qd_meas = meter.measure(q_true, qd_true)
        started = time.perf_counter_ns()
        tau_cmd = np.asarray(controller.step(q_meas, qd_meas, q_ref[k], qd_ref[k], qdd_ref[k]),
                             dtype=np.float64)
        step_ns[k] = time.perf_counter_ns() - started
        tau = np.clip(tau_cmd, -limits, limits)
        rec["q_meas"][k], rec["qd_meas"][k], rec["tau_cmd"][k], rec["tau"][k] = q_meas, qd_meas, tau_cmd, tau
        if not np.all(np.isfinite(tau_cmd)):
            status, message, last = "aborted", f"stopped at t = {t[k]:.3f} s: the controller returned " \
                                               f"a non-finite torque", k
            break
        if k == n - 1:
            break
        external = sum((np.array(d.torque_Nm) for d in disturbances if d.start_s <= t[k] < d.end_s),
                       np.zeros(3))
        plant.advance(tau + external, ts)
        if progress is not None:
            progress(k + 1, n)

    keep = slice(0, last + 1)
    a_ref = robot.arrays
    q_keep = rec["q"][keep]
    tip_ref = np.array([_tip_position(a_ref.joint_pos, a_ref.joint_axis, a_ref.tip, qr) for qr in q_ref[keep]])
    tip = np.array([_tip_position(a_ref.joint_pos, a_ref.joint_axis, a_ref.tip, qi)
                    if np.all(np.isfinite(qi)) else np.full(3, np.nan) for qi in q_keep])
    meta = {
        "status": status,
        "message": message,
        "sample_time_s": ts,
        "scenario": {"name": scenario.name, "duration_s": scenario.duration_s,
                     "phases": [vars(p) for p in scenario.phases],
                     "payload_changes": [{"time_s": c.time_s, "mass_kg": c.payload.mass_kg}
                                         for c in scenario.payload_changes]},
        "controller": controller.describe(),
        "plant": getattr(plant, "name", type(plant).__name__),
        "sensor": vars(sensor_config),
        "seed": seed,
        "step_time_us": {"median": float(np.median(step_ns[keep]) / 1e3),
                         "p99": float(np.percentile(step_ns[keep], 99) / 1e3)},
    }
    return Result(t=t[keep], q_ref=q_ref[keep], qd_ref=qd_ref[keep], qdd_ref=qdd_ref[keep],
                  q=q_keep, qd=rec["qd"][keep], q_meas=rec["q_meas"][keep], qd_meas=rec["qd_meas"][keep],
                  tau_cmd=rec["tau_cmd"][keep], tau=rec["tau"][keep], payload_kg=payload_kg[keep],
                  tip_ref=tip_ref, tip=tip, tip_error=np.linalg.norm(tip_ref - tip, axis=1), meta=meta)
