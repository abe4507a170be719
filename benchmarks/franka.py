"""The Franka driver against franky-sim (docs/FRANKA.md): each controller through the 25 s `paper`
scenario on the simulated FR3 (payload changes in its physics), beside the same drive on nnsmc's own
simulation of the FR3; the rest error per phase, the robot's lost periods, the controller's step per
period apart from the driver's own compute and from libfranka's readOnce / writeOnce.

    python benchmarks/franka.py [--controllers cnnsmc,dnnsmc] [--out FILE.json] [--keep DIR]

Each controller is driven twice, both with the FR3's 1000 N m/s torque-rate limit: cold, then warm,
from the state the first drive learned (docs/FRANKA.md, "The torque-rate limit"). About 4 minutes a
controller on this project's 2-core machine (franky-sim runs slower than real time there).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
from contextlib import nullcontext
from datetime import date
from pathlib import Path

from nnsmc.realtime.franka import DriveConfig, drive
from nnsmc.realtime.franka_safety import TORQUE_RATE_NM_S
from nnsmc.realtime.franka_sim import Simulator

REST_MM, SUCCESS, STEP_FRACTION = 0.5, 0.99, 0.10     # the aims: rest error, commanded periods, step p99


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--controllers", default="cnnsmc,dnnsmc")
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("franka.json"))
    parser.add_argument("--keep", type=Path, help="write the drives' records here (default: a temporary folder)")
    args = parser.parse_args()
    cases = []
    with tempfile.TemporaryDirectory() if args.keep is None else nullcontext(args.keep) as folder:
        for i, name in enumerate(args.controllers.split(",")):
            cold = Path(folder) / f"{name}-cold"
            cases.append(_case(name, f"127.0.{os.getpid() % 250 + 1}.{2 * i + 1}", cold, TORQUE_RATE_NM_S, None))
            cases.append(_case(name, f"127.0.{os.getpid() % 250 + 1}.{2 * i + 2}", Path(folder) / f"{name}-warm",
                               TORQUE_RATE_NM_S, cold / f"{name}_state.npz"))
    args.out.write_text(json.dumps({"date": date.today().isoformat(), "machine": platform.platform(),
                                    "cpus": os.cpu_count(), "cases": cases}, indent=1) + "\n")
    print(f"wrote {args.out}")


def _case(name: str, host: str, out: Path, torque_rate: float | None, state: Path | None) -> dict:
    with Simulator(host, "paper") as sim:
        timing = drive(DriveConfig(host, name, "paper", torque_rate_Nm_s=torque_rate, state=state), out)
    sim_to_sim = timing.get("simulated", {})
    case = {"controller": name, "torque_rate_Nm_s": torque_rate, "warm": state is not None,
            "payloads_applied": sim.payloads, **timing,
                    "aims": {"completed": timing["status"] == "completed",
                     "rest_below_mm": max(timing["rest_errors_mm"]) < REST_MM,
                     "commanded_fraction": timing["commanded_fraction"]["value"] >= SUCCESS,
                     "step_p99_fraction": timing["controller_step_us"]["p99"] <= STEP_FRACTION * 1e3}}
    print(f"{name} ({'warm, ' if state else 'cold, '}torque rate {torque_rate or 'none'}): {timing['status']}, "
          f"rest [mm] {[round(e, 4) for e in timing['rest_errors_mm']]}, "
          f"commanded {timing['commanded_fraction']['value']:.4f} (lost {timing['lost_periods']}), "
          f"step p50/p99 {timing['controller_step_us']['p50']:.0f}/{timing['controller_step_us']['p99']:.0f} us, "
          f"compute p99 {timing['compute_us']['p99']:.0f} us, "
          f"readOnce p50 {timing['libfranka_read_us']['p50']:.0f} us; "
          f"sim-to-sim max {sim_to_sim.get('max_tip_error_difference_mm')} mm", flush=True)
    return case


if __name__ == "__main__":
    main()
