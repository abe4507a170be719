"""nnsmc's speed as ratios against what a user would pick instead, measured side by side in one process,
alternating, on the same arm (docs/PERFORMANCE.md, "Against the anchors"):

1. the public dynamics and kinematics functions called from Python with NumPy arrays, against
   Pinocchio's equivalents on the arm exported with `to_mjcf` and read by Pinocchio's MJCF parser
   (`mass_matrix` / `crba`, `bias_torque` / `rnea` at zero acceleration, `gravity_torque` /
   `computeGeneralizedGravity`, `forward_dynamics` / `aba`, `tip_position` / `framesForwardKinematics`
   and the tip frame, `tip_jacobian` / `computeFrameJacobian`, world-aligned);
2. the compiled closed loop (CNNSMC on `paper`, learning and all, the RK4 analytic plant) against a
   Python loop over `mujoco.mj_step` with a joint PD at the same 2 ms sample (two 1 ms steps a sample,
   `implicitfast`, no contacts), and against `mujoco.rollout` (MuJoCo's C loop) replaying the torques
   of the nnsmc run open loop: real-time factors and their ratios;
3. one NNSMC step (learn + law) from Python against the same network and update written in PyTorch on
   the CPU (benchmarks/anchor_torch.py), with the largest torque difference over the steps;
4. the Gymnasium environment's step against Gymnasium's own MuJoCo environments `Reacher-v5` and
   `Pusher-v5`, random actions (benchmarks/anchor_gym.py).

Each call is timed in blocks of CALLS calls, the two sides alternated ROUNDS times; the median block
gives a call's time, and the ratio is nnsmc's time over the anchor's (above 1: nnsmc is slower). The
largest difference of the two sides' results is given beside each call (the same arm, the same state).

    python benchmarks/anchors.py [--robots direct-drive,panda,ur5] [--rounds 7] [--sections LIST]
                                 [--out FILE.json] [--baseline FILE.json]

writes FILE.json and beside it FILE.md, the tables (default, when every section runs: benchmarks/anchors.json
and .md; a subset is only printed unless --out is given), and says
which ratio became worse by more than 10 % than in the baseline (default: the committed anchors.json,
read before it is overwritten). Sections 3 and 4 need the `bench` extra (torch, Gymnasium's MuJoCo
environments): `pip install -e ".[bench]"`.
"""

from __future__ import annotations

import argparse
import json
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
HERE = Path(__file__).resolve().parent


def _median_block(fn, rounds_times: list[float]) -> None:
    started = time.perf_counter()
    for _ in range(CALLS):
        fn()
    rounds_times.append((time.perf_counter() - started) / CALLS)


def paired(ours, anchor, rounds: int) -> tuple[float, float]:
    """Median time of a call of each, s, the two alternated `rounds` times (after one warm-up each)."""
    ours(), anchor()
    times: dict[str, list[float]] = {"ours": [], "anchor": []}
    for _ in range(rounds):
        _median_block(ours, times["ours"])
        _median_block(anchor, times["anchor"])
    return float(np.median(times["ours"])), float(np.median(times["anchor"]))


def pinocchio_of(robot: nnsmc.Robot, folder: Path):
    path = folder / f"{robot.name}.xml"
    path.write_text(nnsmc.to_mjcf(robot))
    model = pin.buildModelFromMJCF(str(path))
    return model, model.createData(), model.getFrameId("tip")


def calls(robot: nnsmc.Robot, folder: Path, rounds: int) -> list[dict]:
    """Section 1 for one arm: a row per function."""
    model, data, tip = pinocchio_of(robot, folder)
    rng = np.random.default_rng(0)
    low, high = robot.position_limits_rad.T
    q, qd = rng.uniform(low, high), rng.uniform(-1, 1, robot.n_joints)
    tau = nnsmc.gravity_torque(robot, q)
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
        "forward_dynamics / aba": (lambda: nnsmc.forward_dynamics(robot, q, qd, tau),
                                   lambda: pin.aba(model, data, q, qd, tau)),
        "tip_position / framesForwardKinematics": (lambda: nnsmc.tip_position(robot, q), tip_pin),
        "tip_jacobian / computeFrameJacobian": (lambda: nnsmc.tip_jacobian(robot, q), jac_pin),
    }
    frictionless = robot.without_friction()      # Pinocchio's rnea and aba know no friction
    compare = {"bias_torque / rnea": lambda: nnsmc.bias_torque(frictionless, q, qd),
               "forward_dynamics / aba": lambda: nnsmc.forward_dynamics(frictionless, q, qd, tau)}
    symmetric = {"mass_matrix / crba": lambda m: np.triu(m) + np.triu(m, 1).T}   # crba fills the upper part
    rows = []
    for name, (ours, anchor) in pairs.items():
        ours_s, anchor_s = paired(ours, anchor, rounds)
        theirs = symmetric.get(name, np.asarray)(np.array(anchor()))
        difference = float(np.max(np.abs(np.asarray(compare.get(name, ours)()) - theirs)))
        rows.append({"arm": robot.name, "call": name, "nnsmc_us": 1e6 * ours_s, "anchor_us": 1e6 * anchor_s,
                     "ratio": ours_s / anchor_s, "max_difference": difference})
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
    lines = ["| arm | call (nnsmc / Pinocchio) | nnsmc [µs] | Pinocchio [µs] | ratio | largest difference |",
             "|---|---|---|---|---|---|"]
    for row in report["calls"]:
        lines.append(f"| {row['arm']} | {row['call']} | {row['nnsmc_us']:.2f} | {row['anchor_us']:.2f} | "
                     f"{row['ratio']:.1f}x | {row['max_difference']:.1e} |")
    lines += ["", "| arm | nnsmc CNNSMC, compiled loop [x real time] | Python loop over mj_step, PD [x] | "
              "mujoco.rollout, open loop [x] | nnsmc / mj_step loop | nnsmc / rollout |", "|---|---|---|---|---|---|"]
    for row in report["closed_loop"]:
        f = row["realtime_factor"]
        lines.append(f"| {row['arm']} | {f['nnsmc']:.0f} | {f['mujoco_loop']:.0f} | {f['rollout']:.0f} | "
                     f"{row['nnsmc_over_mujoco_loop']:.2f}x | {row['nnsmc_over_rollout']:.2f}x |")
    if report.get("torch"):
        lines += ["", "| arm | controller | nnsmc step [µs] | PyTorch step [µs] | PyTorch / nnsmc | largest torque "
                  "difference [N m] (of a largest torque) |", "|---|---|---|---|---|---|"]
        for row in report["torch"]:
            lines.append(f"| {row['arm']} | {row['controller']} | {row['nnsmc_us']:.2f} | {row['torch_us']:.1f} | "
                         f"{row['torch_over_nnsmc']:.0f}x | {row['max_torque_difference_Nm']:.1e} "
                         f"({row['max_torque_Nm']:.0f}) |")
    if report.get("gym"):
        lines += ["", "| environment | step [µs] | simulated time a step [s] | x real time | step / nnsmc's |",
                  "|---|---|---|---|---|"]
        for row in report["gym"]["envs"]:
            lines.append(f"| {row['env']} | {row['step_us']:.1f} | {row['dt_s']:g} | {row['realtime_factor']:.0f} | "
                         f"{row['step_over_nnsmc']:.2f}x |")
    return "\n".join(lines)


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


SECTIONS = ("calls", "loop", "torch", "gym")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="direct-drive,panda,ur5")
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--sections", default=",".join(SECTIONS), help=f"some of {','.join(SECTIONS)}")
    parser.add_argument("--out", type=Path, help="default: anchors.json here, when every section runs")
    parser.add_argument("--baseline", type=Path, default=HERE / "anchors.json")
    args = parser.parse_args()
    sections = args.sections.split(",")
    if unknown := sorted(set(sections) - set(SECTIONS)):
        parser.error(f"unknown sections {unknown}: choose from {', '.join(SECTIONS)}")
    baseline = json.loads(args.baseline.read_text()) if args.baseline.exists() else {}
    robots = [nnsmc.builtin_robot(name) for name in args.robots.split(",")]
    report = {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": platform.node(), "rounds": args.rounds,
              "calls_per_block": CALLS, "pinocchio": pin.__version__, "mujoco": mujoco.__version__}
    with tempfile.TemporaryDirectory() as folder:
        if "calls" in sections:
            report["calls"] = [row for robot in robots for row in calls(robot, Path(folder), args.rounds)]
        if "loop" in sections:
            report["closed_loop"] = [closed_loop(robot, Path(folder), max(3, args.rounds // 2)) for robot in robots]
    if "torch" in sections:
        import anchor_torch

        report["torch"] = [anchor_torch.compare(nnsmc.builtin_robot("direct-drive"), name, TORCH_STEPS, args.rounds)
                           for name in ("cnnsmc", "dnnsmc")]
    if "gym" in sections:
        import anchor_gym

        report["gym"] = anchor_gym.compare(GYM_STEPS, args.rounds)
    table = f"Measured {report['date']} ({report['rounds']} rounds, Pinocchio {pin.__version__}, MuJoCo " \
            f"{mujoco.__version__}; `python benchmarks/anchors.py`):\n\n{markdown(report)}\n"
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
