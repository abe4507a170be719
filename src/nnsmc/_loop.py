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
from .controllers.pd import CONTROLLER_PD, pd_step
from .integrators import _integrate_held
from .kinematics import _tip_position
from .robot import RobotArrays

STATUS_COMPLETED = 0
STATUS_NON_FINITE_STATE = 1
STATUS_JOINT_LIMIT = 2
STATUS_TIP_ERROR = 3
STATUS_NON_FINITE_TORQUE = 4


@kernel
def closed_loop(plant, masses, coms, inertias, plant_index, geometry, q0, substeps, ts, q_ref, qd_ref, qdd_ref,
                external,
                ideal_sensor, resolution, noise_counts, velocity_gain, torque_limits, position_limits,
                max_tip_error, controller_kind, ctrl_mem, ctrl_par, nominal,
                rec_q, rec_qd, rec_q_meas, rec_qd_meas, rec_tau_cmd, rec_tau):
    """Run the loop; fills the records and returns (last sample index, status, joint or -1).

    The plant model in force at sample k is `plant` with link masses, centres of mass and inertias
    masses[i], coms[i], inertias[i] for i = plant_index[k] (one entry per payload state)."""
    n = q_ref.shape[0]
    q = q0.copy()
    qd = np.zeros(3)
    q_prev_meas = np.zeros(3)
    qd_est = np.zeros(3)
    for k in range(n):
        rec_q[k] = q
        rec_qd[k] = qd
        for j in range(3):
            if not (np.isfinite(q[j]) and np.isfinite(qd[j])):
                return k, STATUS_NON_FINITE_STATE, -1
        for j in range(3):
            if q[j] < position_limits[j, 0] or q[j] > position_limits[j, 1]:
                return k, STATUS_JOINT_LIMIT, j
        tip = _tip_position(geometry.joint_pos, geometry.joint_axis, geometry.tip, q)
        tip_ref = _tip_position(geometry.joint_pos, geometry.joint_axis, geometry.tip, q_ref[k])
        if np.sqrt(np.sum((tip - tip_ref) ** 2)) > max_tip_error:
            return k, STATUS_TIP_ERROR, -1
        if ideal_sensor:
            q_meas = q.copy()
            qd_meas = qd.copy()
        else:
            q_meas = np.rint(q / resolution + noise_counts[k]) * resolution
            if k > 0:
                qd_est = qd_est + velocity_gain * ((q_meas - q_prev_meas) / ts - qd_est)
            q_prev_meas = q_meas
            qd_meas = qd_est.copy()
        if controller_kind == CONTROLLER_NNSMC:
            tau_cmd = np.empty(3)
            nnsmc_step(ctrl_mem, ctrl_par, q_meas, qd_meas, q_ref[k], qd_ref[k], qdd_ref[k], tau_cmd)
        else:
            tau_cmd = pd_step(ctrl_par, nominal, q_meas, qd_meas, q_ref[k], qd_ref[k])
        tau = np.minimum(np.maximum(tau_cmd, -torque_limits), torque_limits)
        rec_q_meas[k] = q_meas
        rec_qd_meas[k] = qd_meas
        rec_tau_cmd[k] = tau_cmd
        rec_tau[k] = tau
        for j in range(3):
            if not np.isfinite(tau_cmd[j]):
                return k, STATUS_NON_FINITE_TORQUE, -1
        if k == n - 1:
            break
        i = plant_index[k]
        current = RobotArrays(plant.joint_pos, plant.joint_axis, masses[i], coms[i], inertias[i], plant.rotor,
                              plant.viscous, plant.coulomb, plant.coulomb_eps, plant.gravity, plant.tip)
        q, qd = _integrate_held(current, q, qd, tau + external[k], ts, substeps)
    return n - 1, STATUS_COMPLETED, -1


@kernel
def tip_batch(joint_pos, joint_axis, tip, q):
    """Tip positions (N, 3) of joint angles (N, 3); NaN rows stay NaN."""
    out = np.full((q.shape[0], 3), np.nan)
    for k in range(q.shape[0]):
        if np.all(np.isfinite(q[k])):
            out[k] = _tip_position(joint_pos, joint_axis, tip, q[k])
    return out
