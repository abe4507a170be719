"""Where a sample of the compiled closed loop goes (docs/PERFORMANCE.md, "Against the anchors"): the `paper`
run with CNNSMC and with PD on the analytic plant, against its parts each run alone in a compiled loop
over the run's samples, the parts alternated `--rounds` times in one process (medians, µs a sample):

- `plant`: the plant's advance over one 2 ms sample (RK4, 2 steps: 8 forward dynamics);
- `forward dynamics`: one evaluation of qdd (link frames, Newton-Euler bias, CRBA mass matrix, Cholesky);
- `tip`: one tip position (the stop rule's, once a sample);
- `cnnsmc step`: the controller's compiled step (network pass, law, learning) on the run's measurements.

    python benchmarks/loop_parts.py [--robots direct-drive,panda,ur5] [--rounds 7] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numba
import numpy as np

import nnsmc
from nnsmc.controllers.compiled import controller_step
from nnsmc.model import vecn as vn
from nnsmc.model.dynamics_kernels import accelerations, arm_model
from nnsmc.model.kinematics import tip_point
from nnsmc.sim.integrators import _integrate

HERE = Path(__file__).resolve().parent


@numba.njit
def _plant(arm, q, qd, tau, count):
    for _ in range(count):
        q, qd = _integrate(arm, q, qd, tau, 0.002, 2)
    return q


@numba.njit
def _forward_dynamics(arm, q, qd, tau, count):
    for _ in range(count):
        q = vn.axpy(q, 1e-9, accelerations(arm, q, qd, tau))      # each call depends on the last
    return q


@numba.njit
def _tips(geometry, q):
    total = 0.0
    for k in range(q.shape[0]):
        total += tip_point(geometry, q[k])[0]
    return total


@numba.njit
def _steps(kind, mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau):
    for k in range(q.shape[0]):
        controller_step(kind, mem, par, nominal, like, q[k], qd[k], q_ref[k], qd_ref[k], qdd_ref[k], tau)


def parts(robot: nnsmc.Robot, rounds: int) -> dict:
    """The µs a sample of each part for one arm (module docstring)."""
    scenario = nnsmc.scenario("paper", robot=robot)
    result = nnsmc.simulate(robot, nnsmc.make_controller("cnnsmc", robot, 0), scenario)
    n = len(result.t)
    rows = {name: np.ascontiguousarray(getattr(result, name)) for name in
            ("q", "qd", "q_meas", "qd_meas", "q_ref", "qd_ref", "qdd_ref", "tau")}
    like = tuple(rows["q"][0].tolist())
    state = tuple(rows["q"][n // 2].tolist()), tuple(rows["qd"][n // 2].tolist()), tuple(rows["tau"][n // 2].tolist())
    arm = arm_model(robot.arrays, like)
    controller = nnsmc.make_controller("cnnsmc", robot, 0)
    kind, mem, par, nominal = controller.compiled()
    fresh, tau = mem.copy(), np.zeros(robot.n_joints)

    def step_all():
        mem[:] = fresh
        _steps(kind, mem, par, nominal, like, rows["q_meas"], rows["qd_meas"], rows["q_ref"], rows["qd_ref"],
               rows["qdd_ref"], tau)

    timed = {"paper, cnnsmc": lambda: nnsmc.simulate(robot, nnsmc.make_controller("cnnsmc", robot, 0), scenario),
             "paper, pd": lambda: nnsmc.simulate(robot, nnsmc.make_controller("pd", robot, 0), scenario),
             "plant": lambda: _plant(arm, *state, n),
             "forward dynamics": lambda: _forward_dynamics(arm, *state, n),
             "tip": lambda: _tips(robot.arrays, rows["q"]),
             "cnnsmc step": step_all}
    times: dict[str, list[float]] = {name: [] for name in timed}
    for run in timed.values():
        run()                                                     # compiles
    for _ in range(rounds):
        for name, run in timed.items():
            started = time.perf_counter()
            run()
            times[name].append((time.perf_counter() - started) / n * 1e6)
    return {"arm": robot.name, "samples": n, "us_per_sample": {k: float(np.median(v)) for k, v in times.items()}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="direct-drive,panda,ur5")
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--out", type=Path, default=HERE / "loop_parts.json")
    args = parser.parse_args()
    report = {"date": time.strftime("%Y-%m-%d %H:%M"), "rounds": args.rounds,
              "arms": [parts(nnsmc.builtin_robot(name), args.rounds) for name in args.robots.split(",")]}
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    names = list(report["arms"][0]["us_per_sample"])
    print("| arm | " + " | ".join(f"{name} [µs]" for name in names) + " |")
    print("|---|" + "---|" * len(names))
    for row in report["arms"]:
        print(f"| {row['arm']} | " + " | ".join(f"{row['us_per_sample'][name]:.2f}" for name in names) + " |")


if __name__ == "__main__":
    main()
