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
   of the nnsmc run open loop: real-time factors and their ratios.

Each call is timed in blocks of CALLS calls, the two sides alternated ROUNDS times; the median block
gives a call's time, and the ratio is nnsmc's time over the anchor's (above 1: nnsmc is slower). The
largest difference of the two sides' results is given beside each call (the same arm, the same state).

    python benchmarks/anchors.py [--robots direct-drive,panda,ur5] [--rounds 7] [--sections calls,loop]
                                 [--against REV] [--out FILE.json]

writes FILE.json and beside it FILE.md, the tables (default benchmarks/anchors.json, .md).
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


def markdown(report: dict) -> str:
    before = report.get("against")
    extra = f" {before} [µs] | {before} ratio | same result |" if before else ""
    lines = ["| arm | call (nnsmc / Pinocchio) | nnsmc [µs] | Pinocchio [µs] | ratio | largest difference |" + extra,
             "|---|---|---|---|---|---|" + "---|" * (3 if before else 0)]
    for row in report.get("calls", []):
        same = "yes" if row.get("same_as_before") else "no"
        cells = f" {row['before_us']:.2f} | {row['before_ratio']:.1f}x | {same} |" if before else ""
        lines.append(f"| {row['arm']} | {row['call']} | {row['nnsmc_us']:.2f} | {row['anchor_us']:.2f} | "
                     f"{row['ratio']:.1f}x | {row['max_difference']:.1e} |" + cells)
    if "closed_loop" in report:
        lines += ["", "| arm | nnsmc CNNSMC, compiled loop [x real time] | Python loop over mj_step, PD [x] | "
                  "mujoco.rollout, open loop [x] | nnsmc / mj_step loop | nnsmc / rollout |",
                  "|---|---|---|---|---|---|"]
    for row in report.get("closed_loop", []):
        f = row["realtime_factor"]
        lines.append(f"| {row['arm']} | {f['nnsmc']:.0f} | {f['mujoco_loop']:.0f} | {f['rollout']:.0f} | "
                     f"{row['nnsmc_over_mujoco_loop']:.2f}x | {row['nnsmc_over_rollout']:.2f}x |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="direct-drive,panda,ur5")
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--sections", default="calls,loop")
    parser.add_argument("--against", metavar="REV", help="time this earlier revision's calls too")
    parser.add_argument("--out", type=Path, default=HERE / "anchors.json")
    args = parser.parse_args()
    robots = [nnsmc.builtin_robot(name) for name in args.robots.split(",")]
    sections = set(args.sections.split(","))
    before = None
    if args.against:
        from against import export

        sha, before = export(args.against)
    with tempfile.TemporaryDirectory() as folder:
        here = Path(folder)
        report = {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": platform.node(), "rounds": args.rounds,
                  "calls_per_block": CALLS, "pinocchio": pin.__version__, "mujoco": mujoco.__version__,
                  "load_average": os.getloadavg()}
        if before is not None:
            report["against"] = sha[:7]
        if "calls" in sections:
            report["calls"] = [row for robot in robots for row in calls(robot, here, args.rounds, before)]
        if "loop" in sections:
            report["closed_loop"] = [closed_loop(robot, here, max(3, args.rounds // 2)) for robot in robots]
    load = ", ".join(f"{x:.1f}" for x in report["load_average"])
    table = f"Measured {report['date']} ({report['rounds']} rounds, Pinocchio {pin.__version__}, MuJoCo " \
            f"{mujoco.__version__}, load average {load} at the start; `python benchmarks/anchors.py " \
            f"--sections {args.sections}{' --against ' + args.against if args.against else ''}`):\n\n" \
            f"{markdown(report)}\n"
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    args.out.with_suffix(".md").write_text(table)
    print(table)


if __name__ == "__main__":
    main()
