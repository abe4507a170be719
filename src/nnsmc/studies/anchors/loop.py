"""The `loop` and `accuracy` anchors.

- `loop`: the compiled closed loop (CNNSMC on `paper`, learning and all, the RK4 analytic plant) against
  a Python loop over `mujoco.mj_step` with a joint PD at the same 2 ms sample (two 1 ms steps a sample,
  `implicitfast`, no contacts), and against `mujoco.rollout` (MuJoCo's C loop) replaying the torques of
  the nnsmc run open loop: real-time factors and their ratios;
- `accuracy`: the plant behind those factors, as the run integrates it (RK4, `substeps` 2 a 2 ms sample),
  against the same plant at FINE_SUBSTEPS (20x finer), over one sample from each true state of the run
  under its torque and over the whole closed-loop run; the largest difference of q (rad) and of the tip
  (mm). MuJoCo's loop beside it: 1 ms `implicitfast` against MuJoCo's RK4 at a 20x finer timestep, one
  sample from the same states (`mujoco.rollout`).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import mujoco.rollout
import numpy as np

from ...controllers import make_controller
from ...controllers.gain_rule import pd_gains
from ...model.kinematics import tip_positions
from ...model.mjcf import to_mjcf
from ...model.robot import Robot
from ...sim.plant import AnalyticPlant
from ...sim.sample_loop import prepare
from ...sim.scenarios import scenario
from ...sim.simulation import simulate
from .timing import alternated, wall

FINE_SUBSTEPS = 40      # RK4 steps of the fine reference a 2 ms sample: 50 µs, 20x the plant's 1 ms


def _pd_gains(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    gains = pd_gains(robot, 0.002)
    return np.array(gains["kp"]), np.array(gains["kd"])


def closed_loop(robot: Robot, folder: Path, rounds: int) -> dict:
    """Real-time factors for one arm of nnsmc's compiled loop (CNNSMC), a Python loop over mj_step with PD,
    and mujoco.rollout of the nnsmc run's torques, each the median of `rounds` alternated runs."""
    paper = scenario("paper", robot=robot)
    simulated_s = paper.duration_s
    make = lambda: make_controller("cnnsmc", robot, 0)
    result = simulate(robot, make(), paper)                            # compiles, and gives the torques
    path = folder / f"{robot.name}-loop.xml"
    path.write_text(to_mjcf(robot, timestep_s=0.001))
    model = mujoco.MjModel.from_xml_path(str(path))
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    data = mujoco.MjData(model)
    kp, kd = _pd_gains(robot)
    q_ref = np.asarray(result.q_ref)
    samples = len(result.t)

    def mujoco_loop():
        mujoco.mj_resetData(model, data)
        data.qpos[:] = q_ref[0]
        for k in range(samples):
            data.ctrl[:] = kp * (q_ref[k] - data.qpos) - kd * data.qvel
            mujoco.mj_step(model, data, 2)

    torques = np.repeat(np.asarray(result.tau), 2, axis=0)[None]       # (1, 2 N, n): one torque a 1 ms step
    state = np.zeros((1, mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)))
    mujoco.mj_resetData(model, data)
    data.qpos[:] = q_ref[0]
    mujoco.mj_getState(model, data, state[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)

    def rollout():
        mujoco.rollout.rollout(model, data, state, torques)

    runs = {"nnsmc": lambda: simulate(robot, make(), paper), "mujoco_loop": mujoco_loop, "rollout": rollout}
    walls = alternated({name: lambda run=run: wall(run) for name, run in runs.items()}, rounds)
    factor = {name: simulated_s / w for name, w in walls.items()}
    return {"arm": robot.name, "simulated_s": simulated_s, "realtime_factor": factor,
            "nnsmc_over_mujoco_loop": factor["nnsmc"] / factor["mujoco_loop"],
            "nnsmc_over_rollout": factor["nnsmc"] / factor["rollout"]}


def _one_sample(robot: Robot, paper, result, substeps: int) -> np.ndarray:
    """q (N - 1, n) at k + 1 of the analytic plant at `substeps` RK4 steps a sample, started at each of the
    run's true states k under its torque, payload and disturbance of sample k."""
    run = prepare(paper, robot)
    plant = AnalyticPlant(robot.with_payload(run.payloads[0]), substeps=substeps)
    q = np.empty_like(result.q[1:])
    for k in range(len(q)):
        plant.set_payload(run.payloads[run.plant_index[k]])
        plant.reset(result.q[k], result.qd[k])
        plant.advance(result.tau[k], paper.sample_time_s, run.external[k])
        q[k] = plant.state[0]
    return q


def _mujoco_one_sample(robot: Robot, folder: Path, result, integrator, per_sample: int) -> np.ndarray:
    """q (N - 1, n) at k + 1 of MuJoCo's model of the arm (to_mjcf, the initial payload) started at each of
    the run's true states k under its torque of sample k held for `per_sample` steps of `integrator`
    (mujoco.rollout, one rollout a sample)."""
    path = folder / f"{robot.name}-one-sample-{per_sample}.xml"
    path.write_text(to_mjcf(robot, timestep_s=0.002 / per_sample))
    model = mujoco.MjModel.from_xml_path(str(path))
    model.opt.integrator = integrator
    data = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    states = np.zeros((len(result.q) - 1, mujoco.mj_stateSize(model, spec)))
    for k in range(len(states)):
        data.qpos[:], data.qvel[:] = result.q[k], result.qd[k]
        mujoco.mj_getState(model, data, states[k], spec)
    torques = np.repeat(np.asarray(result.tau[:-1])[:, None, :], per_sample, axis=1)
    reached, _ = mujoco.rollout.rollout(model, data, states, torques)
    return reached[:, -1, 1:1 + robot.n_joints]


def _differences(robot: Robot, q: np.ndarray, reference: np.ndarray) -> dict:
    """The largest difference of two trajectories q (N, n): of q, rad, and of the tip, mm."""
    tip_gap = np.linalg.norm(tip_positions(robot, q) - tip_positions(robot, reference), axis=1)
    return {"max_q_error_rad": float(np.max(np.abs(q - reference))), "max_tip_error_mm": float(1e3 * np.max(tip_gap))}


def accuracy(robot: Robot, folder: Path) -> dict:
    """The integration error for one arm of the plant of the CNNSMC `paper` run (the analytic plant's default
    RK4) against RK4 at FINE_SUBSTEPS, over one sample from each of the run's states ("one_sample"; the fine
    reference's own error beside it, against twice FINE_SUBSTEPS) and over the whole closed-loop run
    ("run"), and MuJoCo's 1 ms implicitfast against its RK4 at a 20x finer timestep over one sample from the
    same states. (The run's torques replayed open loop are no test: the arm without its feedback drifts
    apart from any difference, 1e3 mm at the fine step too.)"""
    paper = scenario("paper", robot=robot)
    make = lambda: make_controller("cnnsmc", robot, 0)
    result = simulate(robot, make(), paper)
    fine_plant = AnalyticPlant(robot.with_payload(paper.initial_payload), substeps=FINE_SUBSTEPS)
    fine_run = simulate(robot, make(), paper, plant=fine_plant)
    default = _one_sample(robot, paper, result, AnalyticPlant(robot).substeps)
    fine = _one_sample(robot, paper, result, FINE_SUBSTEPS)
    mj_fine = _mujoco_one_sample(robot, folder, result, mujoco.mjtIntegrator.mjINT_RK4, 40)
    return {"arm": robot.name, "samples": len(result.t), "fine_substeps": FINE_SUBSTEPS,
            "replay_equals_run_rad": float(np.max(np.abs(default - result.q[1:]))),
            "one_sample": _differences(robot, default, fine),
            "reference_itself": _differences(robot, fine, _one_sample(robot, paper, result, 2 * FINE_SUBSTEPS)),
            "run": _differences(robot, np.asarray(result.q), np.asarray(fine_run.q)),
            "mujoco_implicitfast": _differences(robot, _mujoco_one_sample(
                robot, folder, result, mujoco.mjtIntegrator.mjINT_IMPLICITFAST, 2), mj_fine)}
