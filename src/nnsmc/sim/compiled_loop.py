"""The whole closed loop of simulation.py compiled into one kernel, for the analytic plant and the
registered controllers that expose a compiled step (every built-in one: controllers/compiled.py).

It performs, sample by sample, exactly the operations of the Python loop (sample_loop.py), which
remains the reference and the path for any other plant or controller; a test runs both and compares.
Events are resolved beforehand into arrays: the plant model in force at each sample, the external
torque at each sample, and the encoder noise of each sample.
"""

from __future__ import annotations

import numpy as np

from .._jit import kernel
from ..controllers.compiled import controller_step
from ..model import vec3 as v3
from ..model import vecn as vn
from ..model.dynamics_kernels import arm_model
from ..model.kinematics import tip_point
from ..model.robot import RobotArrays
from .integrators import _integrate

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
def closed_loop(plant, masses, coms, inertias, plant_index, geometry, q0, substeps, ts, q_ref, qd_ref, qdd_ref,
                tip_ref, external,
                ideal_sensor, resolution, noise_counts, velocity_gain, torque_limits, position_limits,
                max_tip_error, controller_kind, ctrl_mem, ctrl_par, nominal,
                rec_q, rec_qd, rec_q_meas, rec_qd_meas, rec_tau_cmd, rec_tau):
    """Run the loop; fills the records and returns (last sample index, status, joint or -1).

    The plant model in force at sample k is `plant` with link masses, centres of mass and inertias
    masses[i], coms[i], inertias[i] for i = plant_index[k] (one entry per payload state). The state
    lives in joint tuples (q0 is one: its length, the number of joints, is part of this kernel's
    type); tip_ref (N, 3) is the tip at q_ref (Run.tip_ref, by the same tip_point); the controller reads the
    measurement from, and writes its torque into, the record rows."""
    n = q_ref.shape[0]
    q = q0
    qd = vn.zeros_like(q0)
    q_prev_meas = qd
    qd_est = qd
    model_index = -1
    arm = arm_model(plant, q0)
    for k in range(n):
        for j in range(len(q)):
            rec_q[k, j] = q[j]
            rec_qd[k, j] = qd[j]
        for j in range(len(q)):
            if not (np.isfinite(q[j]) and np.isfinite(qd[j])):
                return k, STATUS_NON_FINITE_STATE, -1
        for j in range(len(q)):
            if q[j] < position_limits[j, 0] or q[j] > position_limits[j, 1]:
                return k, STATUS_JOINT_LIMIT, j
        tip_error = v3.sub(tip_point(geometry, q), v3.of(tip_ref[k]))
        if np.sqrt(v3.dot(tip_error, tip_error)) > max_tip_error:
            return k, STATUS_TIP_ERROR, -1
        q_meas = rec_q_meas[k]
        qd_meas = rec_qd_meas[k]
        if ideal_sensor:
            for j in range(len(q)):
                q_meas[j] = q[j]
                qd_meas[j] = qd[j]
        else:
            for j in range(len(q)):     # encoder: the true angle in counts plus noise, rounded
                q_meas[j] = np.rint(q[j] / resolution + noise_counts[k, j]) * resolution
                if k > 0:
                    raw = (q_meas[j] - q_prev_meas[j]) / ts
                    qd_est = vn.put(qd_est, j, qd_est[j] + (raw - qd_est[j]) * velocity_gain)
                q_prev_meas = vn.put(q_prev_meas, j, q_meas[j])
                qd_meas[j] = qd_est[j]
        tau_cmd = rec_tau_cmd[k]
        controller_step(controller_kind, ctrl_mem, ctrl_par, nominal, q, q_meas, qd_meas, q_ref[k], qd_ref[k],
                        qdd_ref[k], tau_cmd)
        tau = q
        for j in range(len(q)):
            tau = vn.put(tau, j, _clip(tau_cmd[j], torque_limits[j]))
            rec_tau[k, j] = tau[j]
        for j in range(len(q)):
            if not np.isfinite(tau_cmd[j]):
                return k, STATUS_NON_FINITE_TORQUE, -1
        if k == n - 1:
            break
        i = plant_index[k]
        if i != model_index:
            arm = arm_model(RobotArrays(plant.joint_pos, plant.joint_rot, plant.rotated, plant.joint_axis,
                                        plant.prismatic, masses[i], coms[i], inertias[i], plant.rotor, plant.viscous,
                                        plant.coulomb, plant.coulomb_eps, plant.gravity, plant.tip), q)
            model_index = i
        for j in range(len(q)):
            tau = vn.put(tau, j, tau[j] + external[k, j])
        q, qd = _integrate(arm, q, qd, tau, ts, substeps)
    return n - 1, STATUS_COMPLETED, -1
