"""The Python engine of the closed loop (simulation.py), one sample at a time: the scenario prepared
into a run (prepare), the stop rules and their messages, and SampleLoop, which senses, records the
command and the clipped torque and advances the plant; on the analytic plant a sample's acting and
the next sensing are one compiled call (act_analytic). simulate runs it, and so does the Gymnasium
environment, step by step.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import entry, kernel
from .._validation import require_memory
from ..errors import ConfigError
from ..model.kinematics import tip_positions
from ..model.robot import Robot
from . import compiled_loop
from .plant import Plant, advance_state
from .sample import Q_MEAS, QD, QD_MEAS, TAU, TAU_CMD, Q, Run, _state_status, command_sample, empty_record, sense_sample
from .scenario_types import Scenario
from .sensors import Sensor, SensorConfig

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
    """The loop's constants for _command, _sense and act_analytic in one array (Numba types each argument
    passed from Python, a scalar as dearly as an array): the torque limits, the lower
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
    argument on each call from Python (its cost: benchmarks/HISTORY.md, "The kernels' machine code
    called directly")."""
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
