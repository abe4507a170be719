"""The closed loop: sensor -> controller -> torque clip (zero-order hold) -> plant, at Ts.

At each sample k (t_k = k Ts): scheduled events at or before t_k take effect, the sensor turns the
true state into (q_meas, qd_est), the controller returns tau_cmd, the motors apply
clip(tau_cmd, +-limit) plus any disturbance, held constant while the plant integrates to t_k+1.

Two engines run this loop: "python" (this module, any plant and controller) and "compiled"
(_loop.py: the analytic plant with a controller that has a compiled step); "auto" picks the
compiled one when it can. Both give the same record; only the Python engine times each step.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import _loop
from ._validation import positive_float
from .controllers.base import Controller
from .errors import ConfigError
from .estimators import lowpass_gain
from .kinematics import _tip_position, tip_positions
from .plant import AnalyticPlant, Plant
from .result import Result
from .robot import Robot
from .scenarios import Scenario
from .sensors import Sensor, SensorConfig

ProgressCallback = Callable[[int, int], None]
MAX_TIP_ERROR_M = 0.25
ENGINES = ("auto", "python", "compiled")
RECORDED = ("q", "qd", "q_meas", "qd_meas", "tau_cmd", "tau")


@dataclass
class _Run:
    """What both engines need: references, events resolved per sample, and the record to fill."""

    t: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    qdd_ref: np.ndarray
    plant_index: np.ndarray     # (N,) which payload state is in force at each sample
    payloads: list              # the payload states, initial first
    external: np.ndarray        # (N, 3) disturbance torque at each sample
    rec: dict


def _prepare(scenario: Scenario) -> _Run:
    n = scenario.n_samples
    t = np.arange(n) * scenario.sample_time_s
    q_ref, qd_ref, qdd_ref = scenario.trajectory.sample(t)
    payloads = [scenario.initial_payload, *(c.payload for c in scenario.payload_changes)]
    change_times = np.array([c.time_s for c in scenario.payload_changes])
    plant_index = np.searchsorted(change_times, t + 1e-9, side="right").astype(np.int64)
    external = np.zeros((n, 3))
    for d in scenario.disturbances:
        external[(d.start_s <= t) & (t < d.end_s)] += d.torque_Nm
    rec = {name: np.full((n, 3), np.nan) for name in RECORDED}
    return _Run(t, q_ref, qd_ref, qdd_ref, plant_index, payloads, external, rec)


def _state_problem(robot: Robot, q: np.ndarray, qd: np.ndarray, q_ref: np.ndarray,
                   max_tip_error_m: float) -> str | None:
    """Why the run must stop (non-finite state, joint limit left, diverged), or None."""
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
        return "the state became non-finite"
    limits = robot.position_limits_rad
    outside = np.nonzero((q < limits[:, 0]) | (q > limits[:, 1]))[0]
    if outside.size:
        return _limit_message(robot, int(outside[0]), q)
    error = _tip_error(robot, q, q_ref)
    if error > max_tip_error_m:
        return _tip_message(error, max_tip_error_m)
    return None


def _tip_error(robot: Robot, q: np.ndarray, q_ref: np.ndarray) -> float:
    """Distance (m) between the tip at q and at q_ref (Eq. 40)."""
    a = robot.arrays
    return float(np.linalg.norm(_tip_position(a.joint_pos, a.joint_axis, a.tip, q)
                                - _tip_position(a.joint_pos, a.joint_axis, a.tip, q_ref)))


def _limit_message(robot: Robot, j: int, q: np.ndarray) -> str:
    lo, hi = robot.position_limits_rad[j]
    return f"joint {j + 1} left its position limits [{lo}, {hi}] rad (q = {q[j]:.4f} rad)"


def _tip_message(error: float, max_tip_error_m: float) -> str:
    return f"the tip error {error * 1e3:.1f} mm exceeds {max_tip_error_m * 1e3:.1f} mm (diverged)"


def _run_python(robot, controller, scenario, plant, sensor_config, seed, max_tip_error_m, run: _Run,
                progress) -> tuple[int, str, np.ndarray]:
    ts = scenario.sample_time_s
    n = len(run.t)
    meter = Sensor(sensor_config, ts, seed=seed)
    step_ns = np.zeros(n, dtype=np.int64)
    limits = robot.torque_limits_Nm
    rec = run.rec
    plant.reset(scenario.q0_rad, np.zeros(3))
    for k in range(n):
        if k == 0 or run.plant_index[k] != run.plant_index[k - 1]:
            plant.set_payload(run.payloads[run.plant_index[k]])
        q_true, qd_true = plant.state
        rec["q"][k], rec["qd"][k] = q_true, qd_true
        reason = _state_problem(robot, q_true, qd_true, run.q_ref[k], max_tip_error_m)
        if reason is not None:
            return k, f"stopped at t = {run.t[k]:.3f} s: {reason}", step_ns[:k + 1]
        q_meas, qd_meas = meter.measure(q_true, qd_true)
        started = time.perf_counter_ns()
        tau_cmd = np.asarray(controller.step(q_meas, qd_meas, run.q_ref[k], run.qd_ref[k], run.qdd_ref[k]),
                             dtype=np.float64)
        step_ns[k] = time.perf_counter_ns() - started
        tau = np.clip(tau_cmd, -limits, limits)
        rec["q_meas"][k], rec["qd_meas"][k], rec["tau_cmd"][k], rec["tau"][k] = q_meas, qd_meas, tau_cmd, tau
        if not np.all(np.isfinite(tau_cmd)):
            return k, f"stopped at t = {run.t[k]:.3f} s: the controller returned a non-finite torque", \
                step_ns[:k + 1]
        if k == n - 1:
            break
        plant.advance(tau, ts, run.external[k])
        if progress is not None:
            progress(k + 1, n)
    return n - 1, "", step_ns


def _run_compiled(robot, controller, scenario, plant: AnalyticPlant, sensor_config, seed, max_tip_error_m,
                  run: _Run, progress) -> tuple[int, str, None]:
    n = len(run.t)
    kind, mem, par, nominal = controller.compiled()
    models = [plant.robot.with_payload(p).arrays for p in run.payloads]   # only link 3 differs
    noise = Sensor(sensor_config, scenario.sample_time_s, seed=seed).noise_sequence(n)
    rec = run.rec
    last, status, joint = _loop.closed_loop(
        models[0], np.array([m.mass for m in models]), np.array([m.com for m in models]),
        np.array([m.inertia for m in models]), run.plant_index, robot.arrays, np.array(scenario.q0_rad), plant.substeps,
        scenario.sample_time_s, run.q_ref, run.qd_ref, run.qdd_ref, run.external,
        sensor_config.mode == "ideal", sensor_config.resolution_rad, noise,
        lowpass_gain(sensor_config.velocity_cutoff_hz, scenario.sample_time_s), robot.torque_limits_Nm,
        robot.position_limits_rad, max_tip_error_m, kind, mem, par, nominal,
        rec["q"], rec["qd"], rec["q_meas"], rec["qd_meas"], rec["tau_cmd"], rec["tau"])
    if progress is not None:
        progress(n - 1, n)
    at = f"stopped at t = {run.t[last]:.3f} s: "
    if status == _loop.STATUS_NON_FINITE_STATE:
        return last, at + "the state became non-finite", None
    if status == _loop.STATUS_JOINT_LIMIT:
        return last, at + _limit_message(robot, joint, rec["q"][last]), None
    if status == _loop.STATUS_TIP_ERROR:
        return last, at + _tip_message(_tip_error(robot, rec["q"][last], run.q_ref[last]), max_tip_error_m), None
    if status == _loop.STATUS_NON_FINITE_TORQUE:
        return last, at + "the controller returned a non-finite torque", None
    return last, "", None


def simulate(robot: Robot, controller: Controller, scenario: Scenario, *, plant: Plant | None = None,
             sensor: SensorConfig | None = None, seed: int = 0, max_tip_error_m: float = MAX_TIP_ERROR_M,
             engine: str = "auto", progress: ProgressCallback | None = None) -> Result:
    """Run `controller` on the plant (default: AnalyticPlant(robot)) through `scenario`.

    `robot` is the true arm; the controller only gets what the sensor measures. A run whose state
    turns non-finite, leaves the joint limits, or whose tip error exceeds max_tip_error_m (the run
    has diverged) stops there: the record is kept up to that sample and meta["status"] is "aborted"
    with the reason in meta["message"]. engine: "auto", "python" or "compiled" (module docstring).
    """
    max_tip_error_m = positive_float("max_tip_error_m", max_tip_error_m)
    if engine not in ENGINES:
        raise ConfigError(f"engine must be one of {list(ENGINES)}, got {engine!r}")
    ts = scenario.sample_time_s
    if abs(controller.sample_time_s - ts) > 1e-12:
        raise ConfigError(f"controller sampling time {controller.sample_time_s} s differs from the "
                          f"scenario's {ts} s")
    plant = plant if plant is not None else AnalyticPlant(robot.with_payload(scenario.initial_payload))
    sensor_config = sensor if sensor is not None else SensorConfig()
    can_compile = type(plant) is AnalyticPlant and controller.compiled() is not None
    if engine == "compiled" and not can_compile:
        raise ConfigError("the compiled engine needs the analytic plant and a controller with a compiled "
                          "step; use engine='python'")
    use_compiled = engine == "compiled" or (engine == "auto" and can_compile)
    run = _prepare(scenario)
    controller.reset()
    runner = _run_compiled if use_compiled else _run_python
    last, message, step_ns = runner(robot, controller, scenario, plant, sensor_config, seed, max_tip_error_m,
                                    run, progress)
    return _record(robot, controller, scenario, plant, sensor_config, seed, run, last, message, step_ns,
                   "compiled" if use_compiled else "python")


def _record(robot, controller, scenario, plant, sensor_config, seed, run: _Run, last: int, message: str,
            step_ns, engine: str) -> Result:
    keep = slice(0, last + 1)
    tip_ref = tip_positions(robot, run.q_ref[keep])
    tip = tip_positions(robot, run.rec["q"][keep])
    payload_kg = np.array([p.mass_kg for p in run.payloads])[run.plant_index[keep]]
    meta = {
        "status": "aborted" if message else "completed",
        "message": message,
        "sample_time_s": scenario.sample_time_s,
        "scenario": {"name": scenario.name, "duration_s": scenario.duration_s,
                     "phases": [vars(p) for p in scenario.phases],
                     "payload_changes": [{"time_s": c.time_s, "mass_kg": c.payload.mass_kg}
                                         for c in scenario.payload_changes]},
        "controller": controller.describe(),
        "plant": getattr(plant, "name", type(plant).__name__),
        "sensor": vars(sensor_config),
        "seed": seed,
        "engine": engine,
    }
    if step_ns is not None:
        meta["step_time_us"] = {"median": float(np.median(step_ns) / 1e3),
                                "p99": float(np.percentile(step_ns, 99) / 1e3)}
    rec = run.rec
    return Result(t=run.t[keep], q_ref=run.q_ref[keep], qd_ref=run.qd_ref[keep], qdd_ref=run.qdd_ref[keep],
                  q=rec["q"][keep], qd=rec["qd"][keep], q_meas=rec["q_meas"][keep], qd_meas=rec["qd_meas"][keep],
                  tau_cmd=rec["tau_cmd"][keep], tau=rec["tau"][keep], payload_kg=payload_kg,
                  tip_ref=tip_ref, tip=tip, tip_error=np.linalg.norm(tip_ref - tip, axis=1), meta=meta)
