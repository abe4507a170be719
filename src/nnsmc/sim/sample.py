"""What the Python engine (sample_loop.py) and the MuJoCo engine (_mujoco_loop.py) share, sample by
sample: the prepared run and its record (Run, empty_record), and the kernels of one sample's stop
rules and sensor (sense_sample) and motors (command_sample), with compiled_loop.py's status codes."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .._jit import kernel
from ..model import vec3 as v3
from ..model.kinematics import tip_point
from ..model.robot import unpacked
from . import compiled_loop
from .sensors import measure_into

RECORDED = ("q", "qd", "q_meas", "qd_meas", "tau_cmd", "tau")
Q, QD, Q_MEAS, QD_MEAS, TAU_CMD, TAU = range(len(RECORDED))     # their rows in a record


@dataclass
class Run:
    """What both engines need: references, events resolved per sample, and the record to fill."""

    t: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    qdd_ref: np.ndarray
    tip_ref: np.ndarray         # (N, 3) the tip at the reference, m
    plant_index: np.ndarray     # (N,) which payload state is in force at each sample
    payloads: list              # the payload states, initial first
    external: np.ndarray        # (N, n) disturbance torque at each sample
    record: np.ndarray          # (len(RECORDED), N, n) the recorded series, NaN until written

    @cached_property
    def rec(self) -> dict[str, np.ndarray]:
        """The record's series by name, (N, n) views of `record`."""
        return dict(zip(RECORDED, self.record))


def empty_record(n_samples: int, n_joints: int) -> np.ndarray:
    """RECORDED's series in one array (len(RECORDED), n_samples, n_joints), NaN: the kernel a step of
    the Python loop calls takes it as one argument."""
    return np.full((len(RECORDED), n_samples, n_joints), np.nan)


@kernel
def _state_status(q, qd, lower, upper, arm, tip_ref, max_tip_error: float):
    """The stop rules of one sample, in the compiled loop's order: (status, joint or -1, tip error m);
    status is one of compiled_loop's STATUS_* codes (STATUS_COMPLETED: go on)."""
    for j in range(q.shape[0]):
        if not (np.isfinite(q[j]) and np.isfinite(qd[j])):
            return compiled_loop.STATUS_NON_FINITE_STATE, -1, np.nan
    for j in range(q.shape[0]):
        if q[j] < lower[j] or q[j] > upper[j]:
            return compiled_loop.STATUS_JOINT_LIMIT, j, np.nan
    d = v3.sub(tip_point(arm, q), v3.of(tip_ref))
    error = np.sqrt(v3.dot(d, d))
    return (compiled_loop.STATUS_TIP_ERROR if error > max_tip_error else compiled_loop.STATUS_COMPLETED), -1, error


@kernel
def sense_sample(k, q_true, qd_true, rec_q, rec_qd, rec_q_meas, rec_qd_meas, tip_ref, lower, upper, geometry,
                 max_tip_error, ideal, noise, noisy, resolution, gain, ts, sensor_state):
    """SampleLoop.sense at sample k for the plant's true state (n,) each: record it, apply the stop
    rules, measure into the record (noise (N, n): the encoder noise of every sample, counts; geometry:
    RobotArrays.packed()); returns (status, joint or -1, tip error m), status a compiled_loop.STATUS_* code."""
    q, qd = rec_q[k], rec_qd[k]
    q[:] = q_true
    qd[:] = qd_true
    status, joint, error = _state_status(q, qd, lower, upper, unpacked(geometry), tip_ref[k], max_tip_error)
    if status == compiled_loop.STATUS_COMPLETED:
        measure_into(q, qd, ideal, noise[k], noisy, resolution, gain, ts, sensor_state, rec_q_meas[k],
                     rec_qd_meas[k])
    return status, joint, error


@kernel
def command_sample(k, rec_tau_cmd, rec_tau, torque_limits) -> int:
    """SampleLoop.act's motors at sample k for the command recorded in rec_tau_cmd[k]: record the
    clipped torque; returns STATUS_NON_FINITE_TORQUE for a non-finite command, else STATUS_COMPLETED."""
    for j in range(rec_tau.shape[1]):
        rec_tau[k, j] = compiled_loop._clip(rec_tau_cmd[k, j], torque_limits[j])
    for j in range(rec_tau.shape[1]):
        if not np.isfinite(rec_tau_cmd[k, j]):
            return compiled_loop.STATUS_NON_FINITE_TORQUE
    return compiled_loop.STATUS_COMPLETED
