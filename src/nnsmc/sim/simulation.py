"""The closed loop: sensor -> controller -> torque clip (zero-order hold) -> plant, at Ts.

At each sample k (t_k = k Ts): scheduled events at or before t_k take effect, the sensor turns the
true state into (q_meas, qd_est), the controller returns tau_cmd, the motors apply
clip(tau_cmd, +-limit) plus any disturbance, held constant while the plant integrates to t_k+1.

Three engines run this loop: "python" (this module, any plant and controller), "compiled"
(compiled_loop.py: the analytic plant with a controller that has a compiled step) and "mujoco"
(_mujoco_loop.py: the MuJoCo plant stepped from kernels, any controller); "auto" picks "compiled"
or "mujoco" when it can. All give the same record; the Python and MuJoCo engines time each step a
controller takes in Python.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from .._jit import entry, kernel
from .._validation import integer, positive_float, require_memory, typed
from ..analysis.result import Result
from ..controllers.base import Controller
from ..controllers.compiled import compiled_step
from ..errors import ConfigError
from ..model.kinematics import tip_position_kernel, tip_positions
from ..model.robot import Robot
from ..sampling import lowpass_gain
from . import compiled_loop
from .plant import AnalyticPlant, Plant, advance_state
from .sample import Q_MEAS, QD, QD_MEAS, TAU, TAU_CMD, Q, Run, _state_status, command_sample, empty_record, sense_sample
from .scenarios import Scenario
from .sensors import Sensor, SensorConfig

ProgressCallback = Callable[[int, int], None]
MAX_TIP_ERROR_M = 0.25
ENGINES = ("auto", "python", "compiled", "mujoco")
# twice the measured peak of a run and its saving (about 400 bytes a sample, every controller and
# plant): the metrics and figures made afterwards copy some of the series
BYTES_PER_SAMPLE = 800


def require_memory_for(scenario: Scenario) -> None:
    """Refuse, before anything is allocated, a scenario whose record would not fit in memory."""
    require_memory(f"a run of {scenario.n_samples} samples ({scenario.duration_s} s at {scenario.sample_time_s} s)",
                   scenario.n_samples * BYTES_PER_SAMPLE)


def prepare(scenario: Scenario, robot: Robot) -> Run:
    require_memory_for(scenario)
    n = scenario.n_samples
    t = np.arange(n) * scenario.sample_time_s
    q_ref, qd_ref, qdd_ref = scenario.trajectory.sample(t)
    payloads = [scenario.initial_payload, *(c.payload for c in scenario.payload_changes)]
    change_times = np.array([c.time_s for c in scenario.payload_changes])
    plant_index = np.searchsorted(change_times, t + 1e-9, side="right").astype(np.int64)
    external = np.zeros((n, robot.n_joints))
    for d in scenario.disturbances:
        external[(d.start_s <= t) & (t < d.end_s)] += d.torque_Nm
    return Run(t, q_ref, qd_ref, qdd_ref, tip_positions(robot, q_ref), plant_index, payloads, external,
                empty_record(n, robot.n_joints))


def _tip_error(robot: Robot, q: np.ndarray, q_ref: np.ndarray) -> float:
    """Distance (m) between the tip at q and at q_ref (Eq. 40)."""
    return float(np.linalg.norm(tip_position_kernel(robot.arrays, q) - tip_position_kernel(robot.arrays, q_ref)))


def _limit_message(robot: Robot, j: int, q: np.ndarray) -> str:
    lo, hi = robot.position_limits_rad[j]
    return f"joint {j + 1} left its position limits [{lo}, {hi}] rad (q = {q[j]:.4f} rad)"


def _reason(robot: Robot, status: int, joint: int, q: np.ndarray, tip_error_m: float,
            max_tip_error_m: float) -> str | None:
    """Why a run stops at state q with compiled_loop's `status` (None: STATUS_COMPLETED, it goes on)."""
    if status == compiled_loop.STATUS_NON_FINITE_STATE:
        return "the state became non-finite"
    if status == compiled_loop.STATUS_JOINT_LIMIT:
        return _limit_message(robot, joint, q)
    if status == compiled_loop.STATUS_TIP_ERROR:
        return f"the tip error {tip_error_m * 1e3:.1f} mm exceeds {max_tip_error_m * 1e3:.1f} mm (diverged)"
    if status == compiled_loop.STATUS_NON_FINITE_TORQUE:
        return "the controller returned a non-finite torque"
    return None


# _constants' scalars, after its three (n,) blocks (torque limits, lower and upper position limits)
_TS, _MAX_TIP_ERROR, _IDEAL, _NOISY, _RESOLUTION, _GAIN = range(6)


def _constants(robot: Robot, sensor: Sensor, sample_time_s: float, max_tip_error_m: float) -> np.ndarray:
    """The loop's constants for _command, _sense and act_analytic in one array (an argument costs
    about 0.3 us to pass from Python here, a scalar as much as an array): the torque limits, the lower
    and the upper position limits (n each), then the scalars at 3 n + _TS, ...: Ts, the largest tip
    error, the sensor's ideal and noisy flags (1 or 0), its resolution and velocity gain."""
    lower, upper = robot.position_limits_rad.T
    sensing = (sample_time_s, max_tip_error_m, sensor.config.mode == "ideal", sensor.noisy,
               sensor.config.resolution_rad, sensor.velocity_gain)
    return np.concatenate((robot.torque_limits_Nm, lower, upper, np.array(sensing, dtype=np.float64)))


@kernel
def _command(k, tau_cmd, record, constants) -> int:
    """command_sample for the command tau_cmd (n,) at sample k, recorded in `record` (empty_record)
    with the torque limits of `constants` (_constants)."""
    record[TAU_CMD, k] = tau_cmd
    return command_sample(k, record[TAU_CMD], record[TAU], constants[:tau_cmd.shape[0]])


@kernel
def _sense(k, q_true, qd_true, record, tip_ref, geometry, noise, sensor_state, constants):
    """sense_sample at sample k with the loop's record (empty_record) and constants (_constants)."""
    n = q_true.shape[0]
    s = constants[3 * n:]                       # the scalars
    return sense_sample(k, q_true, qd_true, record[Q], record[QD], record[Q_MEAS], record[QD_MEAS], tip_ref,
                        constants[n:2 * n], constants[2 * n:3 * n], geometry, s[_MAX_TIP_ERROR], s[_IDEAL] != 0.0,
                        noise, s[_NOISY] != 0.0, s[_RESOLUTION], s[_GAIN], s[_TS], sensor_state)


@kernel
def act_analytic(k, tau_cmd, model, x, like, substeps, external, record, tip_ref, geometry, noise, sensor_state,
                 constants):
    """SampleLoop.act at sample k (not the last) on the analytic plant, in one call: record tau_cmd
    and the clipped torque (_command), advance the plant's state x over Ts, then _sense at k + 1;
    returns sense_sample's (status, joint, tip error), or (STATUS_NON_FINITE_TORQUE, -1, NaN) at k.
    The loop's series and constants come packed (empty_record, _constants): Numba types every
    argument on each call from Python, about 0.3 us each on this project's machine."""
    if _command(k, tau_cmd, record, constants) != compiled_loop.STATUS_COMPLETED:
        return compiled_loop.STATUS_NON_FINITE_TORQUE, -1, np.nan
    n = len(like)
    advance_state(model, x, like, record[TAU, k], external[k], constants[3 * n + _TS], substeps)
    return _sense(k + 1, x[:n], x[n:], record, tip_ref, geometry, noise, sensor_state, constants)


class StopRules:
    """The loop's stop rules for one robot (non-finite state, a joint outside its position limits, a
    tip error beyond max_tip_error_m), in the compiled loop's order."""

    def __init__(self, robot: Robot, max_tip_error_m: float) -> None:
        self.robot, self.max_tip_error_m = robot, max_tip_error_m
        self._arm = robot.arrays
        self._lower, self._upper = robot.position_limits_rad.T.copy()

    def check(self, q: np.ndarray, qd: np.ndarray, tip_ref: np.ndarray) -> tuple[str | None, float]:
        """(why the run must stop at this state, or None; the tip error in m, NaN if not reached)."""
        status, joint, error = _state_status(q, qd, self._lower, self._upper, self._arm, tip_ref,
                                             self.max_tip_error_m)
        return _reason(self.robot, status, joint, q, error, self.max_tip_error_m), error


class SampleLoop:
    """The Python engine, one sample at a time (simulate's loop, and the Gymnasium environment's).

    At sample k, `sense()` puts the scheduled payload in force, records the true state, applies the
    stop rules and measures (`measurement()`); `act(tau_cmd)` records the command and the clipped
    torque and, unless k is the last sample, advances the plant to k + 1 and senses there (on the
    analytic plant, all in one compiled call, act_analytic(k, tau_cmd, *acting), then `acted`). Both
    say whether the run goes on; `message` says why it stopped; `restart(seed)` begins again.
    """

    def __init__(self, robot: Robot, scenario: Scenario, plant: Plant, sensor_config: SensorConfig, seed: int,
                 max_tip_error_m: float, run: Run | None = None) -> None:
        """`run`: the scenario already prepared (prepare) with an empty record, to skip preparing it."""
        self.robot, self.plant, self.max_tip_error_m = robot, plant, max_tip_error_m
        self.sample_time_s = scenario.sample_time_s
        self.run = run if run is not None else prepare(scenario, robot)
        self.n_samples = len(self.run.t)
        self._last = self.n_samples - 1
        self._q0 = scenario.q0_rad
        self._shape = (robot.n_joints,)
        self.meter = Sensor(sensor_config, scenario.sample_time_s, seed=seed)
        self._analytic = plant.engine == "compiled"     # advanced by the compiled kernels (act_analytic)
        index = self.run.plant_index
        self._payload_changes = {0, *(np.flatnonzero(index[1:] != index[:-1]) + 1).tolist()}
        self._constants = _constants(robot, self.meter, self.sample_time_s, max_tip_error_m)
        self._geometry = robot.arrays.packed()
        self._act = None        # act_analytic's machine code for this loop's arguments (_bind_plant)
        self._begin(seed)

    def _begin(self, seed: int) -> None:
        self.k = 0
        self.message = ""
        self.tip_error_m = math.nan        # Eq. (40) at sample k, once it has been sensed
        meter, run, n = self.meter, self.run, self.robot.n_joints
        meter.reset(seed)
        noise = meter.noise_sequence(self.n_samples, n)       # the draws `measure` would make, sample by sample
        self._sensing = (run.record, run.tip_ref, self._geometry, noise, meter.filter_state(n), self._constants)
        self.plant.reset(self._q0, np.zeros(n))
        self._bind_plant()

    def _bind_plant(self) -> None:
        """act_analytic's arguments after k and tau_cmd, again whenever the plant's model changes (a
        payload change), and its machine code for their types, once."""
        if not self._analytic:
            return
        plant = self.plant
        self.acting = (plant.model, plant.x, plant.like, plant.substeps, self.run.external, *self._sensing)
        if self._act is None:
            self._act = entry(act_analytic, 0, np.zeros(self._shape), *self.acting)

    def restart(self, seed: int) -> None:
        """Back to sample 0 (the next sense() is its) with the record's rows written so far NaN again,
        the plant at rest at the scenario's q0 and the sensor's noise seeded by `seed`."""
        self.run.record[:, :self.k + 1] = np.nan
        self._begin(seed)

    @property
    def at_end(self) -> bool:
        """True at the scenario's last sample (its torque is recorded, not applied)."""
        return self.k == self._last

    def reference(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q_ref, qd_ref, qdd_ref at sample k."""
        return self.run.q_ref[self.k], self.run.qd_ref[self.k], self.run.qdd_ref[self.k]

    def measurement(self) -> tuple[np.ndarray, np.ndarray]:
        """(q_meas, qd_est) sensed at sample k, copies."""
        rec = self.run.rec
        return rec["q_meas"][self.k].copy(), rec["qd_meas"][self.k].copy()

    def _set_payload(self) -> None:
        """Put the payload scheduled at sample k in force, where it changes (and at k = 0)."""
        if self.k in self._payload_changes:
            self.plant.set_payload(self.run.payloads[self.run.plant_index[self.k]])
            self._bind_plant()

    def acted(self, status: int, joint: int, tip_error_m: float) -> bool:
        """act's bookkeeping after act_analytic(k, tau_cmd, *acting) returned (status, joint, tip
        error): k + 1 and its payload, unless the torque was non-finite; act's return value. For act,
        and for a caller whose kernel calls act_analytic (the Gymnasium step, which observes too)."""
        if status != compiled_loop.STATUS_NON_FINITE_TORQUE:
            self.k += 1
            self._set_payload()
        return self._sensed(status, joint, tip_error_m)

    def _sensed(self, status: int, joint: int, tip_error_m: float) -> bool:
        """True when `status` lets the run go on past sample k; else False, with `message` set."""
        self.tip_error_m = tip_error_m
        if status == compiled_loop.STATUS_COMPLETED:
            return True
        reason = _reason(self.robot, status, joint, self.run.rec["q"][self.k], tip_error_m, self.max_tip_error_m)
        self.message = f"stopped at t = {self.run.t[self.k]:.3f} s: {reason}"
        return False

    def sense(self) -> bool:
        """Sense sample k; False when a stop rule ends the run here."""
        self._set_payload()
        q_true, qd_true = self.plant.state
        return self._sensed(*_sense(self.k, q_true, qd_true, *self._sensing))

    def act(self, tau_cmd: np.ndarray) -> bool:
        """Apply tau_cmd (n,) clipped to the motor limits over [t_k, t_k+1) and sense at k + 1; False
        when the run ends instead: a non-finite command at k (k stays), a stop rule at k + 1, or k the
        last sample (its command is only recorded)."""
        tau_cmd = np.ascontiguousarray(tau_cmd, dtype=np.float64)     # as act_analytic's machine code needs
        if tau_cmd.shape != self._shape:
            raise ConfigError(f"the torque command must have shape {self._shape}, got {tau_cmd.shape}")
        k = self.k
        if self._analytic and k != self._last:
            return self.acted(*self._act(k, tau_cmd, *self.acting))
        status = _command(k, tau_cmd, self.run.record, self._constants)
        if status != compiled_loop.STATUS_COMPLETED:
            return self._sensed(status, -1, math.nan)
        if k == self._last:
            return False
        self.plant.advance(self.run.rec["tau"][k], self.sample_time_s, self.run.external[k])
        self.k = k + 1
        return self.sense()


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
    last, status, joint = compiled_loop.closed_loop(
        models[0], np.array([m.mass for m in models]), np.array([m.com for m in models]),
        np.array([m.inertia for m in models]), run.plant_index, robot.arrays, tuple(scenario.q0_rad), plant.substeps,
        scenario.sample_time_s, run.q_ref, run.qd_ref, run.qdd_ref, run.external,
        sensor_config.mode == "ideal", sensor_config.resolution_rad, noise,
        lowpass_gain(sensor_config.velocity_cutoff_hz, scenario.sample_time_s), robot.torque_limits_Nm,
        robot.position_limits_rad, max_tip_error_m, kind, mem, par, nominal,
        rec["q"], rec["qd"], rec["q_meas"], rec["qd_meas"], rec["tau_cmd"], rec["tau"])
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
    """Run `controller` on the plant (default: AnalyticPlant(robot)) through `scenario`.

    `robot` is the true arm; the controller only gets what the sensor measures. A run whose state
    turns non-finite, leaves the joint limits, or whose tip error exceeds max_tip_error_m (the run
    has diverged) stops there: the record is kept up to that sample and meta["status"] is "aborted"
    with the reason in meta["message"]. engine: "auto", "python", "compiled" or "mujoco" (module docstring).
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
