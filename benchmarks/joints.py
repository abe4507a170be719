"""Speed against the number of joints, measured in one run (docs/PERFORMANCE.md, "Against the number
of joints"): for the built-in arms (2, 3 and 7 joints) and for fixed random revolute chains of 1 to 7
joints,

1. the plant's integration over one 2 ms sample (RK4, 2 substeps: 8 forward dynamics), called
   inside a compiled loop: median of 15 repeats of 20,000 samples;
2. the CNNSMC step as the loop calls it from Python (`ctrl.step`): median of 20,000 calls;
3. the `paper` scenario (25 s, 12,501 samples) with CNNSMC and with PD on the analytic plant
   (the compiled loop): the median wall time of 5 runs and the real-time factor.

    python benchmarks/joints.py [--out FILE.json] [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numba
import numpy as np

import nnsmc
from nnsmc.model.dynamics_kernels import arm_model
from nnsmc.model.robots import random_chain
from nnsmc.sim.integrators import _integrate
from nnsmc.sim.scenarios import reference_poses


@numba.njit
def _samples(arm, q, qd, tau, count):
    """count plant samples (2 ms, 2 RK4 substeps), the state carried from one to the next."""
    for _ in range(count):
        q, qd = _integrate(arm, q, qd, tau, 0.002, 2)
    return q


def plant_sample_us(robot: nnsmc.Robot, repeats: int) -> float:
    start, goal = reference_poses(robot)
    arm = arm_model(robot.arrays, tuple(start.tolist()))
    q, qd = tuple(start.tolist()), tuple((0.1 * (goal - start)).tolist())
    tau = tuple(nnsmc.gravity_torque(robot, start).tolist())
    _samples(arm, q, qd, tau, 10)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        _samples(arm, q, qd, tau, 20000)
        times.append((time.perf_counter() - t0) / 20000 * 1e6)
    return float(np.median(times))


def step_us(robot: nnsmc.Robot, name: str) -> float:
    ctrl = nnsmc.make_controller(name, robot)
    start, goal = reference_poses(robot)
    zeros = np.zeros(robot.n_joints)
    ctrl.step(start, zeros, goal, zeros, zeros)
    times = np.empty(20000)
    for k in range(len(times)):
        t0 = time.perf_counter_ns()
        ctrl.step(start, zeros, goal, zeros, zeros)
        times[k] = time.perf_counter_ns() - t0
    return float(np.median(times) / 1e3)


def scenario_speed(robot: nnsmc.Robot, name: str, runs: int = 5) -> dict:
    scen = nnsmc.scenario("paper", robot=robot)
    ctrl = nnsmc.make_controller(name, robot)
    result = nnsmc.simulate(robot, ctrl, scen)
    walls = []
    for _ in range(runs):
        t0 = time.perf_counter()
        result = nnsmc.simulate(robot, ctrl, scen)
        walls.append(time.perf_counter() - t0)
    wall = float(np.median(walls))
    return {"wall_s": wall, "real_time_factor": scen.duration_s / wall, "engine": result.meta["engine"],
            "status": result.meta["status"], "max_tip_error_mm": float(np.nanmax(result.tip_error) * 1e3)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("benchmarks/joints.json"))
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    arms = [nnsmc.builtin_robot(name) for name in ("pelican", "direct-drive", "panda")]
    arms += [random_chain(n) for n in range(1, 8)]
    rows = []
    for robot in arms:
        row = {"robot": robot.name, "joints": robot.n_joints,
               "plant_sample_us": plant_sample_us(robot, args.repeats),
               "cnnsmc_step_us": step_us(robot, "cnnsmc"),
               "paper_cnnsmc": scenario_speed(robot, "cnnsmc"), "paper_pd": scenario_speed(robot, "pd")}
        rows.append(row)
        print(f"{row['robot']:>13} n={row['joints']}  plant sample {row['plant_sample_us']:.2f} us  "
              f"cnnsmc step {row['cnnsmc_step_us']:.2f} us  "
              f"paper RTF cnnsmc {row['paper_cnnsmc']['real_time_factor']:.0f}x"
              f" ({row['paper_cnnsmc']['status']})  pd {row['paper_pd']['real_time_factor']:.0f}x", flush=True)
    args.out.write_text(json.dumps({"date": time.strftime("%Y-%m-%d %H:%M"), "python": platform.python_version(),
                                    "numba": numba.__version__, "rows": rows}, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
