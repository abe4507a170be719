"""The closed loop: sensor -> controller -> torque clip (zero-order hold) -> plant, at Ts.

At each sample k (t_k = k Ts): scheduled events at or before t_k take effect, the sensor turns the
true state into (q_meas, qd_est), the controller returns tau_cmd, the motors apply
clip(tau_cmd, +-limit) plus any disturbance, held constant while the plant integrates to t_k+1.

Three engines run this loop: "python" (sample_loop.py, any plant and controller), "compiled"
(compiled_loop.py: the analytic plant with a controller that has a compiled step) and "mujoco"
(_mujoco_loop.py: the MuJoCo plant stepped from kernels, any controller); "auto" picks "compiled"
or "mujoco" when it can. All give the same record; the Python and MuJoCo engines time each step a
controller takes in Python. This module chooses the engine, runs it and turns the record into a Result.
"""

from __future__ import annotations

import inspect
import math
import time
from collections.abc import Callable

import numpy as np

from .._jit import entry
from .._validation import integer, positive_float, typed
from ..analysis.result import Result
from ..controllers.base import Controller
from ..controllers.compiled import compiled_step
from ..errors import ConfigError
from ..model.kinematics import tip_position_kernel, tip_positions
from ..model.robot import Robot
from ..sampling import lowpass_gain
from . import compiled_loop
from .plant import AnalyticPlant, Plant
from .sample import Run
from .sample_loop import BYTES_PER_SAMPLE as BYTES_PER_SAMPLE
from .sample_loop import SampleLoop, _reason, prepare
from .sample_loop import StopRules as StopRules
from .sample_loop import act_analytic as act_analytic
from .sample_loop import require_memory_for as require_memory_for
from .scenario_types import Scenario
from .sensors import Sensor, SensorConfig

ProgressCallback = Callable[[int, int], None]
MAX_TIP_ERROR_M = 0.25
ENGINES = ("auto", "python", "compiled", "mujoco")
# closed_loop's argument typed as its value (_jit.entry's `literal`): the controller's kind
KIND_ARGUMENT = list(inspect.signature(compiled_loop.closed_loop.py_func).parameters).index("controller_kind")


def _tip_error(robot: Robot, q: np.ndarray, q_ref: np.ndarray) -> float:
    """Distance (m) between the tip at q and at q_ref (Eq. 40)."""
    return float(np.linalg.norm(tip_position_kernel(robot.arrays, q) - tip_position_kernel(robot.arrays, q_ref)))


def _run_python(controller: Controller, loop: SampleLoop, progress) -> tuple[int, str, np.ndarray]:
    n = loop.n_samples
    step_ns = np.zeros(n, dtype=np.int64)
    going = loop.sense()
    while going:
        k = loop.k
        measured = loop.measurement()
        started = time.perf_counter_ns()
        tau_cmd = controller.step(*measured, *loop.reference())
        step_ns[k] = time.perf_counter_ns() - started
        going = loop.act(tau_cmd)
        if progress is not None and going:
            progress(k + 1, n)
    return loop.k, loop.message, step_ns[:loop.k + 1]


def _run_compiled(robot, controller, scenario, plant: AnalyticPlant, sensor_config, seed, max_tip_error_m,
                  run: Run, progress) -> tuple[int, str, None]:
    n = len(run.t)
    kind, mem, par, nominal = controller.compiled()
    models = [plant.robot.with_payload(p).arrays for p in run.payloads]   # only link 3 differs
    noise = Sensor(sensor_config, scenario.sample_time_s, seed=seed).noise_sequence(n, robot.n_joints)
    rec = run.rec
    args = (models[0], np.array([m.mass for m in models]), np.array([m.com for m in models]),
        np.array([m.inertia for m in models]), run.plant_index, robot.arrays, tuple(scenario.q0_rad), plant.substeps,
        scenario.sample_time_s, run.q_ref, run.qd_ref, run.qdd_ref, run.tip_ref, run.external,
        sensor_config.mode == "ideal", sensor_config.resolution_rad, noise,
        lowpass_gain(sensor_config.velocity_cutoff_hz, scenario.sample_time_s), robot.torque_limits_Nm,
        robot.position_limits_rad, max_tip_error_m, kind, mem, par, nominal,
        rec["q"], rec["qd"], rec["q_meas"], rec["qd_meas"], rec["tau_cmd"], rec["tau"])
    # the controller's kind typed as its value: only that controller's law is compiled into the loop
    last, status, joint = entry(compiled_loop.closed_loop, *args, literal=(KIND_ARGUMENT,))(*args)
    if progress is not None:
        progress(n - 1, n)
    return last, _stop_message(robot, run, last, status, joint, max_tip_error_m), None


def _stop_message(robot: Robot, run: Run, last: int, status: int, joint: int, max_tip_error_m: float) -> str:
    """Why a compiled run ended at sample `last` with compiled_loop's `status` ("" when it completed)."""
    q = run.rec["q"][last]
    error = _tip_error(robot, q, run.q_ref[last]) if status == compiled_loop.STATUS_TIP_ERROR else math.nan
    reason = _reason(robot, status, joint, q, error, max_tip_error_m)
    return "" if reason is None else f"stopped at t = {run.t[last]:.3f} s: {reason}"


def _run_mujoco(robot, controller, scenario, plant, sensor_config, seed, max_tip_error_m, run: Run,
                progress) -> tuple[int, str, np.ndarray | None]:
    from . import _mujoco_loop

    last, status, joint, step_ns = _mujoco_loop.closed_loop(robot, controller, plant, sensor_config, seed,
                                                            max_tip_error_m, run, scenario.sample_time_s,
                                                            scenario.q0_rad, progress)
    return last, _stop_message(robot, run, last, status, joint, max_tip_error_m), step_ns


def simulate(robot: Robot, controller: Controller, scenario: Scenario, *, plant: Plant | None = None,
             sensor: SensorConfig | None = None, seed: int = 0, max_tip_error_m: float = MAX_TIP_ERROR_M,
             engine: str = "auto", progress: ProgressCallback | None = None) -> Result:
    """Run a controller on a plant through a scenario: the closed loop, sampled every Ts.

    The controller only gets what the sensor measures. A run whose state turns non-finite, leaves
    the joint limits, or whose tip error (Eq. 40) exceeds max_tip_error_m (the run has diverged)
    stops there: the record is kept up to that sample and meta["status"] is "aborted" with the
    reason in meta["message"]; otherwise it is "completed".

    Parameters
    ----------
    robot : Robot
        The true arm (the plant's, payload aside); the record's tip is computed on it.
    controller : Controller
        The controller, built for the scenario's sample time; it is reset first.
    scenario : Scenario
        The reference, payloads, disturbances and duration.
    plant : Plant, optional
        The simulated arm; default AnalyticPlant(robot) holding the scenario's initial payload.
    sensor : SensorConfig, optional
        What the controller measures; default SensorConfig() (the encoder and velocity filter).
    seed : int, default 0
        Seed of the sensor's noise, >= 0.
    max_tip_error_m : float, default MAX_TIP_ERROR_M (0.25)
        The tip error past which the run is stopped as diverged, m, > 0.
    engine : {"auto", "python", "compiled", "mujoco"}, default "auto"
        The loop that runs it (module docstring); "auto" takes the fastest the plant and controller
        allow. All give the same record.
    progress : callable, optional
        Called as progress(done, total) with the samples run so far.

    Returns
    -------
    Result
        The record of the run, with its meta (status, message, configuration, step times).

    Raises
    ------
    ConfigError
        If an argument is not of its type, the controller's sample time differs from the scenario's,
        the engine cannot run this plant and controller, or the record would not fit in memory.
    """
    typed("robot", robot, Robot, "an nnsmc.Robot")
    typed("controller", controller, Controller, "an nnsmc.Controller")
    typed("scenario", scenario, Scenario, "an nnsmc.Scenario")
    if plant is not None:
        typed("plant", plant, Plant, "a Plant")
    if sensor is not None:
        typed("sensor", sensor, SensorConfig, "a SensorConfig")
    integer("seed", seed, low=0)
    max_tip_error_m = positive_float("max_tip_error_m", max_tip_error_m)
    if engine not in ENGINES:
        raise ConfigError(f"engine must be one of {list(ENGINES)}, got {engine!r}")
    ts = scenario.sample_time_s
    if abs(controller.sample_time_s - ts) > 1e-12:
        raise ConfigError(f"controller sampling time {controller.sample_time_s} s differs from the "
                          f"scenario's {ts} s")
    plant = plant if plant is not None else AnalyticPlant(robot.with_payload(scenario.initial_payload))
    sensor_config = sensor if sensor is not None else SensorConfig()
    engine = _choose_engine(engine, plant, controller)
    controller.reset()
    if engine == "python":
        loop = SampleLoop(robot, scenario, plant, sensor_config, seed, max_tip_error_m)
        run = loop.run
        last, message, step_ns = _run_python(controller, loop, progress)
    else:
        run = prepare(scenario, robot)
        engine_run = _run_compiled if engine == "compiled" else _run_mujoco
        last, message, step_ns = engine_run(robot, controller, scenario, plant, sensor_config, seed, max_tip_error_m,
                                            run, progress)
    return run_result(robot, controller.describe(), scenario, plant, sensor_config, seed, run, last, message, step_ns,
                      engine, max_tip_error_m, rejected_samples=controller.rejected_samples)


def _choose_engine(engine: str, plant: Plant, controller: Controller) -> str:
    """The engine that runs `engine` ("auto": the fastest one that can) on this plant and controller."""
    has_compiled_step = compiled_step(controller) is not None      # a ConfigError for an unknown kind
    can_compile = plant.engine == "compiled" and has_compiled_step  # the plant's own word (Plant)
    on_mujoco = plant.engine == "mujoco"
    if engine == "compiled" and not can_compile:
        raise ConfigError("the compiled engine needs a plant that declares it (the analytic plant) and a controller "
                          "with a compiled step; use engine='python'")
    if engine == "mujoco" and not on_mujoco:
        raise ConfigError("the mujoco engine needs a plant that declares it (MuJoCoPlant); use engine='python'")
    if engine == "auto":
        return "compiled" if can_compile else "mujoco" if on_mujoco else "python"
    return engine


def run_result(robot, controller: dict, scenario, plant, sensor_config, seed, run: Run, last: int, message: str,
               step_ns, engine: str, max_tip_error_m: float, *, rejected_samples: int | None = None) -> Result:
    """The Result of a run that ended at sample `last`; `controller`: its describe(); rejected_samples:
    the samples its input screen rejected (controllers/_screen.py), where this process ran it."""
    keep = slice(0, last + 1)
    tip_ref = run.tip_ref[keep]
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
        "controller": controller,
        "robot": robot.name,
        "robot_source_sha256": robot.source,
        "joint_names": list(robot.joint_names),
        "plant": getattr(plant, "name", type(plant).__name__),
        "max_tip_error_m": max_tip_error_m,
        "torque_limits_Nm": robot.torque_limits_Nm.tolist(),
        "sensor": vars(sensor_config),
        "seed": seed,
        "engine": engine,
    }
    if rejected_samples is not None:
        meta["rejected_samples"] = rejected_samples
    if step_ns is not None:
        meta["step_time_us"] = {"median": float(np.median(step_ns) / 1e3),
                                "p99": float(np.percentile(step_ns, 99) / 1e3)}
    rec = run.rec
    return Result(t=run.t[keep], q_ref=run.q_ref[keep], qd_ref=run.qd_ref[keep], qdd_ref=run.qdd_ref[keep],
                  q=rec["q"][keep], qd=rec["qd"][keep], q_meas=rec["q_meas"][keep], qd_meas=rec["qd_meas"][keep],
                  tau_cmd=rec["tau_cmd"][keep], tau=rec["tau"][keep], payload_kg=payload_kg,
                  tip_ref=tip_ref, tip=tip, tip_error=np.linalg.norm(tip_ref - tip, axis=1), meta=meta)
