"""nnsmc's speed as ratios against what a user would pick instead, measured side by side in one process,
alternating, on the same arm (docs/PERFORMANCE.md, "Against the anchors"):

1. the public dynamics and kinematics functions called from Python with NumPy arrays, against
   Pinocchio's equivalents on the arm exported with `to_mjcf` and read by Pinocchio's MJCF parser
   (`mass_matrix` / `crba`, `bias_torque` / `rnea` at zero acceleration, `gravity_torque` /
   `computeGeneralizedGravity`, `inverse_dynamics` / `rnea` with an acceleration (nnsmc's adds the
   friction torque, which Pinocchio's arm has not), `forward_dynamics` / `aba`, `tip_position` /
   `framesForwardKinematics` and the tip frame, `tip_jacobian` / `computeFrameJacobian`,
   world-aligned); with --against REV, an earlier revision's function too (benchmarks/against.py
   imports it beside this checkout), timed in the same alternation;
2. the compiled closed loop (CNNSMC on `paper`, learning and all, the RK4 analytic plant) against a
   Python loop over `mujoco.mj_step` with a joint PD at the same 2 ms sample (two 1 ms steps a sample,
   `implicitfast`, no contacts), and against `mujoco.rollout` (MuJoCo's C loop) replaying the torques
   of the nnsmc run open loop: real-time factors and their ratios;
3. the accuracy of the plant behind those factors (`accuracy`): the analytic plant as the run integrates
   it (RK4, `substeps` 2 a 2 ms sample) against the same plant at FINE_SUBSTEPS (20x finer), over one
   sample from each true state of the run under its torque and over the whole closed-loop run; the
   largest difference of q (rad) and of the tip (mm). MuJoCo's loop beside it: 1 ms `implicitfast`
   against MuJoCo's RK4 at a 20x finer timestep, one sample from the same states (`mujoco.rollout`);
4. one NNSMC step (learn + law) from Python against the same network and update written in PyTorch on
   the CPU (benchmarks/anchor_torch.py), with the largest torque difference over the steps;
5. the Gymnasium environment's step against Gymnasium's own MuJoCo environments `Reacher-v5` and
   `Pusher-v5`, random actions (benchmarks/anchor_gym.py).

Each call is timed in blocks of CALLS calls, the two sides alternated ROUNDS times; the median block
gives a call's time, and the ratio is nnsmc's time over the anchor's (above 1: nnsmc is slower). The
largest difference of the two sides' results is given beside each call (the same arm, the same state).

    python benchmarks/anchors.py [--robots direct-drive,panda,ur5] [--rounds 7] [--sections LIST]
                                 [--against REV] [--out FILE.json] [--baseline FILE.json]

writes FILE.json and beside it FILE.md, the tables (default, when every section runs: benchmarks/anchors.json
and .md; a subset is only printed unless --out is given), and says
which ratio became worse by more than 10 % than in the baseline (default: the committed anchors.json,
read before it is overwritten). Sections 4 and 5 need the `bench` extra (torch, Gymnasium's MuJoCo
environments): `pip install -e ".[bench]"`.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import mujoco
import mujoco.rollout
import numpy as np
import pinocchio as pin

import nnsmc

CALLS = 2000
TORCH_STEPS = 1000           # the steps over which the PyTorch step's torques are compared
GYM_STEPS = 2000
FINE_SUBSTEPS = 40      # RK4 steps of the fine reference a 2 ms sample: 50 µs, 20x the plant's 1 ms
HERE = Path(__file__).resolve().parent


def _median_block(fn, rounds_times: list[float]) -> None:
    started = time.perf_counter()
    for _ in range(CALLS):
        fn()
    rounds_times.append((time.perf_counter() - started) / CALLS)


def paired(sides: dict, rounds: int) -> dict[str, float]:
    """Median time of a call of each of `sides` (name: callable), s, the calls alternated `rounds`
    times (after one warm-up each)."""
    times: dict[str, list[float]] = {name: [] for name in sides}
    for fn in sides.values():
        fn()
    for _ in range(rounds):
        for name, fn in sides.items():
            _median_block(fn, times[name])
    return {name: float(np.median(t)) for name, t in times.items()}


def pinocchio_of(robot: nnsmc.Robot, folder: Path):
    path = folder / f"{robot.name}.xml"
    path.write_text(nnsmc.to_mjcf(robot))
    model = pin.buildModelFromMJCF(str(path))
    return model, model.createData(), model.getFrameId("tip")


def calls(robot: nnsmc.Robot, folder: Path, rounds: int, before=None) -> list[dict]:
    """Section 1 for one arm: a row per function (`before`: an earlier revision's package, timed too)."""
    model, data, tip = pinocchio_of(robot, folder)
    rng = np.random.default_rng(0)
    low, high = robot.position_limits_rad.T
    q, qd = rng.uniform(low, high), rng.uniform(-1, 1, robot.n_joints)
    tau = nnsmc.gravity_torque(robot, q)
    qdd = rng.uniform(-1, 1, robot.n_joints)
    zero = np.zeros(robot.n_joints)
    frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def tip_pin():
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[tip].translation.copy()

    def jac_pin():
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        return pin.getFrameJacobian(model, data, tip, frame)[:3].copy()

    pairs = {
        "mass_matrix / crba": (lambda: nnsmc.mass_matrix(robot, q), lambda: pin.crba(model, data, q)),
        "bias_torque / rnea": (lambda: nnsmc.bias_torque(robot, q, qd), lambda: pin.rnea(model, data, q, qd, zero)),
        "gravity_torque / computeGeneralizedGravity": (lambda: nnsmc.gravity_torque(robot, q),
                                                       lambda: pin.computeGeneralizedGravity(model, data, q)),
        "inverse_dynamics / rnea": (lambda: nnsmc.inverse_dynamics(robot, q, qd, qdd),
                                    lambda: pin.rnea(model, data, q, qd, qdd)),
        "forward_dynamics / aba": (lambda: nnsmc.forward_dynamics(robot, q, qd, tau),
                                   lambda: pin.aba(model, data, q, qd, tau)),
        "tip_position / framesForwardKinematics": (lambda: nnsmc.tip_position(robot, q), tip_pin),
        "tip_jacobian / computeFrameJacobian": (lambda: nnsmc.tip_jacobian(robot, q), jac_pin),
    }
    frictionless = robot.without_friction()      # Pinocchio's rnea and aba know no friction
    compare = {"bias_torque / rnea": lambda: nnsmc.bias_torque(frictionless, q, qd),
               "inverse_dynamics / rnea": lambda: nnsmc.inverse_dynamics(frictionless, q, qd, qdd),
               "forward_dynamics / aba": lambda: nnsmc.forward_dynamics(frictionless, q, qd, tau)}
    if before is not None:
        old = before.builtin_robot(robot.name)
        functions = {name.split(" / ")[0]: getattr(before, name.split(" / ")[0]) for name in pairs}
        arguments = {"mass_matrix": (q,), "bias_torque": (q, qd), "gravity_torque": (q,), "tip_position": (q,),
                     "inverse_dynamics": (q, qd, qdd), "forward_dynamics": (q, qd, tau), "tip_jacobian": (q,)}
    symmetric = {"mass_matrix / crba": lambda m: np.triu(m) + np.triu(m, 1).T}   # crba fills the upper part
    rows = []
    for name, (ours, anchor) in pairs.items():
        sides = {"ours": ours, "anchor": anchor}
        if before is not None:
            function, args = functions[name.split(" / ")[0]], arguments[name.split(" / ")[0]]
            sides["before"] = lambda: function(old, *args)
        times = paired(sides, rounds)
        theirs = symmetric.get(name, np.asarray)(np.array(anchor()))
        difference = float(np.max(np.abs(np.asarray(compare.get(name, ours)()) - theirs)))
        row = {"arm": robot.name, "call": name, "nnsmc_us": 1e6 * times["ours"], "anchor_us": 1e6 * times["anchor"],
               "ratio": times["ours"] / times["anchor"], "max_difference": difference}
        if before is not None:
            row |= {"before_us": 1e6 * times["before"], "before_ratio": times["before"] / times["anchor"],
                    "same_as_before": bool(np.array_equal(ours(), sides["before"]()))}
        rows.append(row)
    return rows


def _pd_gains(robot: nnsmc.Robot) -> tuple[np.ndarray, np.ndarray]:
    from nnsmc.controllers import gain_rule

    gains = gain_rule.pd_gains(robot, 0.002)
    return np.array(gains["kp"]), np.array(gains["kd"])


def closed_loop(robot: nnsmc.Robot, folder: Path, rounds: int) -> dict:
    """Section 2 for one arm: real-time factors of nnsmc's compiled loop (CNNSMC), a Python loop over
    mj_step with PD, and mujoco.rollout of the nnsmc run's torques."""
    scenario = nnsmc.scenario("paper", robot=robot)
    simulated_s = scenario.duration_s
    make = lambda: nnsmc.make_controller("cnnsmc", robot, 0)
    result = nnsmc.simulate(robot, make(), scenario)                   # compiles, and gives the torques
    path = folder / f"{robot.name}-loop.xml"
    path.write_text(nnsmc.to_mjcf(robot, timestep_s=0.001))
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

    walls: dict[str, list[float]] = {"nnsmc": [], "mujoco_loop": [], "rollout": []}
    for _ in range(rounds):
        for name, run in (("nnsmc", lambda: nnsmc.simulate(robot, make(), scenario)),
                          ("mujoco_loop", mujoco_loop), ("rollout", rollout)):
            started = time.perf_counter()
            run()
            walls[name].append(time.perf_counter() - started)
    factor = {name: simulated_s / float(np.median(w)) for name, w in walls.items()}
    return {"arm": robot.name, "simulated_s": simulated_s, "realtime_factor": factor,
            "nnsmc_over_mujoco_loop": factor["nnsmc"] / factor["mujoco_loop"],
            "nnsmc_over_rollout": factor["nnsmc"] / factor["rollout"]}


def _one_sample(robot: nnsmc.Robot, scenario, result, substeps: int) -> np.ndarray:
    """q (N - 1, n) at k + 1 of the analytic plant at `substeps` RK4 steps a sample, started at each of the
    run's true states k under its torque, payload and disturbance of sample k."""
    from nnsmc.sim.sample_loop import prepare

    run = prepare(scenario, robot)
    plant = nnsmc.AnalyticPlant(robot.with_payload(run.payloads[0]), substeps=substeps)
    q = np.empty_like(result.q[1:])
    for k in range(len(q)):
        plant.set_payload(run.payloads[run.plant_index[k]])
        plant.reset(result.q[k], result.qd[k])
        plant.advance(result.tau[k], scenario.sample_time_s, run.external[k])
        q[k] = plant.state[0]
    return q


def _mujoco_one_sample(robot: nnsmc.Robot, folder: Path, result, integrator, per_sample: int) -> np.ndarray:
    """q (N - 1, n) at k + 1 of MuJoCo's model of the arm (to_mjcf, the initial payload) started at each of
    the run's true states k under its torque of sample k held for `per_sample` steps of `integrator`
    (mujoco.rollout, one rollout a sample)."""
    path = folder / f"{robot.name}-one-sample-{per_sample}.xml"
    path.write_text(nnsmc.to_mjcf(robot, timestep_s=0.002 / per_sample))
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


def _differences(robot: nnsmc.Robot, q: np.ndarray, reference: np.ndarray) -> dict:
    """The largest difference of two trajectories q (N, n): of q, rad, and of the tip, mm."""
    from nnsmc.model.kinematics import tip_positions

    tip_gap = np.linalg.norm(tip_positions(robot, q) - tip_positions(robot, reference), axis=1)
    return {"max_q_error_rad": float(np.max(np.abs(q - reference))), "max_tip_error_mm": float(1e3 * np.max(tip_gap))}


def accuracy(robot: nnsmc.Robot, folder: Path) -> dict:
    """Section 3 for one arm: the integration error of the plant of the CNNSMC `paper` run (the analytic
    plant's default RK4) against RK4 at FINE_SUBSTEPS, over one sample from each of the run's states
    ("one_sample"; the fine reference's own error beside it, against twice FINE_SUBSTEPS) and over the
    whole closed-loop run ("run"), and MuJoCo's 1 ms implicitfast against its RK4 at a 20x finer timestep
    over one sample from the same states. (The run's torques replayed open loop are no test: the arm
    without its feedback drifts apart from any difference, 1e3 mm at the fine step too.)"""
    scenario = nnsmc.scenario("paper", robot=robot)
    make = lambda: nnsmc.make_controller("cnnsmc", robot, 0)
    result = nnsmc.simulate(robot, make(), scenario)
    fine_plant = nnsmc.AnalyticPlant(robot.with_payload(scenario.initial_payload), substeps=FINE_SUBSTEPS)
    fine_run = nnsmc.simulate(robot, make(), scenario, plant=fine_plant)
    default = _one_sample(robot, scenario, result, nnsmc.AnalyticPlant(robot).substeps)
    fine = _one_sample(robot, scenario, result, FINE_SUBSTEPS)
    mj_fine = _mujoco_one_sample(robot, folder, result, mujoco.mjtIntegrator.mjINT_RK4, 40)
    return {"arm": robot.name, "samples": len(result.t), "fine_substeps": FINE_SUBSTEPS,
            "replay_equals_run_rad": float(np.max(np.abs(default - result.q[1:]))),
            "one_sample": _differences(robot, default, fine),
            "reference_itself": _differences(robot, fine, _one_sample(robot, scenario, result, 2 * FINE_SUBSTEPS)),
            "run": _differences(robot, np.asarray(result.q), np.asarray(fine_run.q)),
            "mujoco_implicitfast": _differences(robot, _mujoco_one_sample(
                robot, folder, result, mujoco.mjtIntegrator.mjINT_IMPLICITFAST, 2), mj_fine)}


def _table(header: str, rows: list[str]) -> list[str]:
    return [header, "|" + "---|" * header.count(" | ") + "---|", *rows, ""]


def markdown(report: dict) -> str:
    """The tables of the sections the report holds."""
    lines: list[str] = []
    if "calls" in report:
        before = report.get("against")
        rows = [f"| {r['arm']} | {r['call']} | {r['nnsmc_us']:.2f} | {r['anchor_us']:.2f} | {r['ratio']:.1f}x | "
                f"{r['max_difference']:.1e} |" + (f" {r['before_us']:.2f} | {r['before_ratio']:.1f}x | "
                                                 f"{'yes' if r['same_as_before'] else 'no'} |" if before else "")
                for r in report["calls"]]
        lines += _table("| arm | call (nnsmc / Pinocchio) | nnsmc [µs] | Pinocchio [µs] | ratio | largest difference |"
                        + (f" {before} [µs] | {before} ratio | same result |" if before else ""), rows)
    if "closed_loop" in report:
        rows = []
        for r in report["closed_loop"]:
            f = r["realtime_factor"]
            rows.append(f"| {r['arm']} | {f['nnsmc']:.0f} | {f['mujoco_loop']:.0f} | {f['rollout']:.0f} | "
                        f"{r['nnsmc_over_mujoco_loop']:.2f}x | {r['nnsmc_over_rollout']:.2f}x |")
        lines += _table("| arm | nnsmc CNNSMC, compiled loop [x real time] | Python loop over mj_step, PD [x] | "
                        "mujoco.rollout, open loop [x] | nnsmc / mj_step loop | nnsmc / rollout |", rows)
    if "accuracy" in report:
        keys = ("one_sample", "reference_itself", "run", "mujoco_implicitfast")
        rows = [f"| {r['arm']} | " + " | ".join(f"{r[k]['max_q_error_rad']:.1e}, {r[k]['max_tip_error_mm']:.1e}"
                                                for k in keys) + " |" for r in report["accuracy"]]
        lines += _table(f"| arm | nnsmc plant (RK4, 1 ms) against RK4 at 1/{FINE_SUBSTEPS // 2} of its step, one "
                        "sample: q [rad], tip [mm] | that reference against one twice finer | the whole `paper` run, "
                        "closed loop | MuJoCo implicitfast 1 ms against its RK4 at 50 µs, one sample |", rows)
    if "torch" in report:
        rows = [f"| {r['arm']} | {r['controller']} | {r['nnsmc_us']:.2f} | {r['torch_us']:.1f} | "
                f"{r['torch_over_nnsmc']:.0f}x | {r['max_torque_difference_Nm']:.1e} ({r['max_torque_Nm']:.0f}) |"
                for r in report["torch"]]
        lines += _table("| arm | controller | nnsmc step [µs] | PyTorch step [µs] | PyTorch / nnsmc | largest torque "
                        "difference [N m] (of a largest torque) |", rows)
    if "gym" in report:
        rows = [f"| {r['env']} | {r['step_us']:.1f} | {r['dt_s']:g} | {r['realtime_factor']:.0f} | "
                f"{r['step_over_nnsmc']:.2f}x |" for r in report["gym"]["envs"]]
        lines += _table("| environment | step [µs] | simulated time a step [s] | x real time | step / nnsmc's |", rows)
    return "\n".join(lines).rstrip("\n")


def ratios(report: dict) -> dict[str, float]:
    """Every ratio of a report by a name, each read so that above 1 is worse for nnsmc."""
    out = {f"{r['arm']} {r['call']}": r["ratio"] for r in report.get("calls", [])}
    out |= {f"{r['arm']} closed loop / mj_step loop": 1 / r["nnsmc_over_mujoco_loop"]
            for r in report.get("closed_loop", [])}
    out |= {f"{r['arm']} {r['controller']} step / PyTorch's": 1 / r["torch_over_nnsmc"]
            for r in report.get("torch", [])}
    if report.get("gym"):
        out |= {f"gym step / {r['env']}'s": 1 / r["step_over_nnsmc"] for r in report["gym"]["envs"][1:]}
    return out


def worse(report: dict, baseline: dict, by: float = 0.10) -> list[str]:
    """The ratios of `report` worse than the same ratio of `baseline` by more than `by`."""
    before = ratios(baseline)
    return [f"{name}: {now:.3g} against {before[name]:.3g} before ({now / before[name] - 1:+.0%})"
            for name, now in ratios(report).items() if name in before and now > (1 + by) * before[name]]


SECTIONS = ("calls", "loop", "accuracy", "torch", "gym")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="direct-drive,panda,ur5")
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--sections", default=",".join(SECTIONS), help=f"some of {','.join(SECTIONS)}")
    parser.add_argument("--against", metavar="REV", help="time this earlier revision's calls too")
    parser.add_argument("--out", type=Path, help="default: anchors.json here, when every section runs")
    parser.add_argument("--baseline", type=Path, default=HERE / "anchors.json")
    args = parser.parse_args()
    sections = args.sections.split(",")
    if unknown := sorted(set(sections) - set(SECTIONS)):
        parser.error(f"unknown sections {unknown}: choose from {', '.join(SECTIONS)}")
    baseline = json.loads(args.baseline.read_text()) if args.baseline.exists() else {}
    robots = [nnsmc.builtin_robot(name) for name in args.robots.split(",")]
    before = None
    if args.against:
        from against import export

        sha, before = export(args.against)
    report = {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": platform.node(), "rounds": args.rounds,
              "calls_per_block": CALLS, "pinocchio": pin.__version__, "mujoco": mujoco.__version__,
              "load_average": os.getloadavg()}
    if before is not None:
        report["against"] = sha[:7]
    with tempfile.TemporaryDirectory() as folder:
        here = Path(folder)
        if "calls" in sections:
            report["calls"] = [row for robot in robots for row in calls(robot, here, args.rounds, before)]
        if "loop" in sections:
            report["closed_loop"] = [closed_loop(robot, here, max(3, args.rounds // 2)) for robot in robots]
        if "accuracy" in sections:
            report["accuracy"] = [accuracy(robot, here) for robot in robots]
    if "torch" in sections:
        import anchor_torch

        report["torch"] = [anchor_torch.compare(nnsmc.builtin_robot("direct-drive"), name, TORCH_STEPS, args.rounds)
                           for name in ("cnnsmc", "dnnsmc")]
    if "gym" in sections:
        import anchor_gym

        report["gym"] = anchor_gym.compare(GYM_STEPS, args.rounds)
    load = ", ".join(f"{x:.1f}" for x in report["load_average"])
    table = f"Measured {report['date']} ({report['rounds']} rounds, Pinocchio {pin.__version__}, MuJoCo " \
            f"{mujoco.__version__}, load average {load} at the start; `python benchmarks/anchors.py " \
            f"--sections {args.sections}{' --against ' + args.against if args.against else ''}`):\n\n" \
            f"{markdown(report)}\n"
    regressions = worse(report, baseline)
    out = args.out or (HERE / "anchors.json" if set(sections) == set(SECTIONS) else None)
    if out is not None:
        out.write_text(json.dumps(report, indent=2) + "\n")
        out.with_suffix(".md").write_text(table)
    print(table)
    print(f"Worse than {args.baseline.name} ({baseline.get('date', 'no baseline')}) by more than 10 %:")
    print("\n".join(f"- {line}" for line in regressions) if regressions else "- none")


if __name__ == "__main__":
    main()
