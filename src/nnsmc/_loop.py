"""The whole closed loop of simulation.py compiled into one kernel, for the analytic plant and the
registered controllers that expose a compiled step (PD and the neural-network sliding-mode law).

It performs, sample by sample, exactly the operations of the Python loop (simulation.py), which
remains the reference and the path for any other plant or controller; a test runs both and compares.
Events are resolved beforehand into arrays: the plant model in force at each sample, the external
torque at each sample, and the encoder noise of each sample.
"""

from __future__ import annotations

import numpy as np

from ._jit import kernel
from .controllers._nnsmc_kernel import nnsmc_step
from .controllers.nnsmc import CONTROLLER_NNSMC
from .controllers.pd import pd_step
from . import _vec3 as v3
from .dynamics import _model
from .integrators import _integrate_tuples
from .kinematics import _tip_point
from .robot import RobotArrays

STATUS_COMPLETED = 0
STATUS_NON_FINITE_STATE = 1
STATUS_JOINT_LIMIT = 2
STATUS_TIP_ERROR = 3
STATUS_NON_FINITE_TORQUE = 4


@kernel
def _clip(x: float, limit: float) -> float:
    """x clipped to [-limit, limit] as np.clip does (NaN stays NaN)."""
    return np.minimum(np.maximum(x, -limit), limit)


@kernel
def _quantize(q, noise_counts, resolution: float):
    """Encoder angles: the true angle in counts plus noise, rounded, back in radians."""
    return (np.rint(q[0] / resolution + noise_counts[0]) * resolution,
            np.rint(q[1] / resolution + noise_counts[1]) * resolution,
            np.rint(q[2] / resolution + noise_counts[2]) * resolution)


@kernel
def closed_loop(plant, masses, coms, inertias, plant_index, geometry, q0, substeps, ts, q_ref, qd_ref, qdd_ref,
                external,
                ideal_sensor, resolution, noise_counts, velocity_gain, torque_limits, position_limits,
                max_tip_error, controller_kind, ctrl_mem, ctrl_par, nominal,
                rec_q, rec_qd, rec_q_meas, rec_qd_meas, rec_tau_cmd, rec_tau):
    """Run the loop; fills the records and returns (last sample index, status, joint or -1).

    The plant model in force at sample k is `plant` with link masses, centres of mass and inertias
    masses[i], coms[i], inertias[i] for i = plant_index[k] (one entry per payload state). The state
    lives in tuples; the controller reads the measurement from, and writes its torque into, the
    record rows."""
    n = q_ref.shape[0]
    q = v3.of(q0)
    qd = v3.ZERO
    q_prev_meas = v3.ZERO
    qd_est = v3.ZERO
    limit = v3.of(torque_limits)
    model_index = -1
    arm = _model(plant)
    for k in range(n):
        v3.store(rec_q[k], q)
        v3.store(rec_qd[k], qd)
        for j in range(3):
            if not (np.isfinite(q[j]) and np.isfinite(qd[j])):
                return k, STATUS_NON_FINITE_STATE, -1
        for j in range(3):
            if q[j] < position_limits[j, 0] or q[j] > position_limits[j, 1]:
                return k, STATUS_JOINT_LIMIT, j
        tip_error = v3.sub(_tip_point(geometry.joint_pos, geometry.joint_axis, geometry.tip, q),
                           _tip_point(geometry.joint_pos, geometry.joint_axis, geometry.tip, q_ref[k]))
        if np.sqrt(v3.dot(tip_error, tip_error)) > max_tip_error:
            return k, STATUS_TIP_ERROR, -1
        if ideal_sensor:
            q_meas = q
            qd_meas = qd
        else:
            q_meas = _quantize(q, noise_counts[k], resolution)
            if k > 0:
                raw = v3.div(v3.sub(q_meas, q_prev_meas), ts)
                qd_est = v3.add(qd_est, v3.scale(v3.sub(raw, qd_est), velocity_gain))
            q_prev_meas = q_meas
            qd_meas = qd_est
        v3.store(rec_q_meas[k], q_meas)
        v3.store(rec_qd_meas[k], qd_meas)
        tau_cmd = rec_tau_cmd[k]
        if controller_kind == CONTROLLER_NNSMC:
            nnsmc_step(ctrl_mem, rec_q_meas[k], rec_qd_meas[k], q_ref[k], qd_ref[k], qdd_ref[k], tau_cmd)
        else:
            v3.store(tau_cmd, pd_step(ctrl_par, nominal, rec_q_meas[k], rec_qd_meas[k], q_ref[k], qd_ref[k]))
        tau = (_clip(tau_cmd[0], limit[0]), _clip(tau_cmd[1], limit[1]), _clip(tau_cmd[2], limit[2]))
        v3.store(rec_tau[k], tau)
        for j in range(3):
            if not np.isfinite(tau_cmd[j]):
                return k, STATUS_NON_FINITE_TORQUE, -1
        if k == n - 1:
            break
        i = plant_index[k]
        if i != model_index:
            arm = _model(RobotArrays(plant.joint_pos, plant.joint_axis, masses[i], coms[i], inertias[i], plant.rotor,
                                     plant.viscous, plant.coulomb, plant.coulomb_eps, plant.gravity, plant.tip))
            model_index = i
        q, qd = _integrate_tuples(arm, q, qd, v3.add(tau, v3.of(external[k])), ts, substeps)
    return n - 1, STATUS_COMPLETED, -1
