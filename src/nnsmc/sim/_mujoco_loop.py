"""The closed loop of simulation.py on the MuJoCo plant, with the Python between MuJoCo's steps removed.

The kernels call MuJoCo's own `mj_step` (the C function of the libmujoco the mujoco package loaded,
bound by name so that the kernels stay in Numba's cache) on the plant's model and data, and read and
write its qpos, qvel, ctrl and qfrc_applied in place. A controller with a compiled step (every
built-in one: controllers/compiled.py) runs every sample between two payload changes in one kernel call; any other
controller is called from Python between two kernel calls per sample (`sense_sample`, `_act`), and
timed.

Per sample these are the operations of SampleLoop, in its order and with its kernels (`sense_sample`:
the stop rules and the sensor; `command_sample`: the motors), so the record is the Python engine's
bit for bit (a test compares them); payload changes go through `MuJoCoPlant.set_payload` as there.
"""

from __future__ import annotations

import time
from pathlib import Path

import mujoco
import numpy as np
from llvmlite import binding
from numba import types

from .._jit import kernel
from ..controllers.compiled import controller_step
from . import compiled_loop
from .mujoco_plant import MuJoCoPlant
from .sample import Run, command_sample, sense_sample
from .sensors import Sensor


def _libmujoco() -> str:
    found = sorted(Path(mujoco.__file__).parent.glob("libmujoco.so*")) or \
        sorted(Path(mujoco.__file__).parent.glob("libmujoco*.dylib")) or \
        sorted(Path(mujoco.__file__).parent.glob("mujoco*.dll"))
    return str(found[0])


binding.load_library_permanently(_libmujoco())
# void mj_step(const mjModel* m, mjData* d); the pointers passed as integers (MjModel._address)
_mj_step = types.ExternalFunction("mj_step", types.void(types.intp, types.intp))


@kernel
def _act(k, last, rec_tau_cmd, rec_tau, torque_limits, external, ctrl, qfrc_applied, model, data, steps):
    """SampleLoop.act at sample k for the command recorded in rec_tau_cmd[k]: record the clipped
    torque and, unless k is the last sample, hold it (plus the disturbance) over `steps` MuJoCo
    steps; returns a compiled_loop.STATUS_* code."""
    if command_sample(k, rec_tau_cmd, rec_tau, torque_limits) != compiled_loop.STATUS_COMPLETED:
        return compiled_loop.STATUS_NON_FINITE_TORQUE
    if k != last:
        ctrl[:] = rec_tau[k]
        qfrc_applied[:] = external[k]
        for _ in range(steps):
            _mj_step(model, data)
    return compiled_loop.STATUS_COMPLETED


@kernel
def _stretch(start, stop, last, qpos, qvel, ctrl, qfrc_applied, model, data, steps, rec_q, rec_qd, rec_q_meas,
             rec_qd_meas, rec_tau_cmd, rec_tau, q_ref, qd_ref, qdd_ref, external, tip_ref, lower, upper, geometry,
             max_tip_error, ideal, noise, noisy, resolution, gain, ts, sensor_state, torque_limits,
             controller_kind, ctrl_mem, ctrl_par, nominal, like):
    """Samples start .. stop - 1 with the controller's compiled step (as compiled_loop.py calls it); returns
    (last sample run, status, joint or -1)."""
    for k in range(start, stop):
        status, joint, _ = sense_sample(k, qpos, qvel, rec_q, rec_qd, rec_q_meas, rec_qd_meas, tip_ref, lower, upper,
                                        geometry, max_tip_error, ideal, noise, noisy, resolution, gain, ts,
                                        sensor_state)
        if status != compiled_loop.STATUS_COMPLETED:
            return k, status, joint
        controller_step(controller_kind, ctrl_mem, ctrl_par, nominal, like, rec_q_meas[k], rec_qd_meas[k], q_ref[k],
                        qd_ref[k], qdd_ref[k], rec_tau_cmd[k])
        status = _act(k, last, rec_tau_cmd, rec_tau, torque_limits, external, ctrl, qfrc_applied, model, data,
                      steps)
        if status != compiled_loop.STATUS_COMPLETED:
            return k, status, -1
    return stop - 1, compiled_loop.STATUS_COMPLETED, -1


def closed_loop(robot, controller, plant: MuJoCoPlant, sensor_config, seed: int, max_tip_error_m: float,
                prepared: Run, sample_time_s: float, q0: np.ndarray,
                progress) -> tuple[int, int, int, np.ndarray | None]:
    """The loop from q0 at rest; fills prepared.rec and returns (last sample, status, joint or -1, the
    wall time in ns of each controller step called from Python, or None for a compiled step)."""
    n = len(prepared.t)
    last = n - 1
    rec, index = prepared.rec, prepared.plant_index
    plant.reset(q0, np.zeros(robot.n_joints))
    model, data = plant.model, plant.data
    mujoco_state = (data.qpos, data.qvel, data.ctrl, data.qfrc_applied, model._address, data._address,
                    plant.steps_in(sample_time_s) if n > 1 else 0)
    lower, upper = robot.position_limits_rad.T.copy()
    sensor = Sensor(sensor_config, sample_time_s, seed=seed)
    sensor_model = (sensor_config.mode == "ideal", sensor.noise_sequence(n, robot.n_joints), sensor.noisy,
                    sensor_config.resolution_rad, sensor.velocity_gain, sample_time_s,
                    sensor.filter_state(robot.n_joints))
    stop_rules = (prepared.tip_ref, lower, upper, robot.arrays.packed(), max_tip_error_m)
    changes = [k for k in range(1, n) if index[k] != index[k - 1]]
    compiled = controller.compiled()
    if compiled is not None:
        bounds = [0, *changes, n]
        for start, stop in zip(bounds[:-1], bounds[1:]):
            plant.set_payload(prepared.payloads[index[start]])
            k, status, joint = _stretch(start, stop, last, *mujoco_state, rec["q"], rec["qd"], rec["q_meas"],
                                        rec["qd_meas"], rec["tau_cmd"], rec["tau"], prepared.q_ref, prepared.qd_ref,
                                        prepared.qdd_ref, prepared.external, *stop_rules, *sensor_model,
                                        robot.torque_limits_Nm, *compiled, (0.0,) * robot.n_joints)
            if progress is not None:
                progress(k, n)
            if status != compiled_loop.STATUS_COMPLETED:
                return k, status, joint, None
        return last, compiled_loop.STATUS_COMPLETED, -1, None
    sensing = (*mujoco_state[:2], rec["q"], rec["qd"], rec["q_meas"], rec["qd_meas"], *stop_rules, *sensor_model)
    acting = (rec["tau_cmd"], rec["tau"], robot.torque_limits_Nm, prepared.external, *mujoco_state[2:])
    step_ns = np.zeros(n, dtype=np.int64)
    changed = set(changes)
    for k in range(n):
        if k == 0 or k in changed:
            plant.set_payload(prepared.payloads[index[k]])
        status, joint, _ = sense_sample(k, *sensing)
        if status != compiled_loop.STATUS_COMPLETED:
            return k, status, joint, step_ns[:k + 1]
        started = time.perf_counter_ns()
        tau_cmd = np.asarray(controller.step(rec["q_meas"][k].copy(), rec["qd_meas"][k].copy(), prepared.q_ref[k],
                                             prepared.qd_ref[k], prepared.qdd_ref[k]), dtype=np.float64)
        step_ns[k] = time.perf_counter_ns() - started
        rec["tau_cmd"][k] = tau_cmd
        status = _act(k, last, *acting)
        if status != compiled_loop.STATUS_COMPLETED:
            return k, status, -1, step_ns[:k + 1]
        if progress is not None and k < last:
            progress(k + 1, n)
    return last, compiled_loop.STATUS_COMPLETED, -1, step_ns
