"""The Franka driver against franky-sim (docs/FRANKA.md): each controller through the 25 s `paper`
scenario on the simulated FR3 (payload changes in its physics), beside the same drive on nnsmc's own
simulation of the FR3; the rest error per phase, the robot's lost periods, the controller's step per
period apart from the driver's own compute and from libfranka's readOnce / writeOnce.

    python benchmarks/franka.py [--controllers cnnsmc,dnnsmc] [--torque-rate NM_S] [--out FILE.json]

About 2 minutes a controller on this project's 2-core machine (franky-sim runs slower than real time
there). --torque-rate 0 (the default here) drives without the rate limit: with the FR3's 1000 N m/s
CNNSMC diverges in its first 0.5 s (docs/FRANKA.md).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
from datetime import date
from pathlib import Path

from nnsmc.realtime.franka import DriveConfig, drive
from nnsmc.realtime.franka_sim import Simulator

REST_MM, SUCCESS, STEP_FRACTION = 0.5, 0.99, 0.10     # the aims: rest error, commanded periods, step p99


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--controllers", default="cnnsmc,dnnsmc")
    parser.add_argument("--torque-rate", type=float, default=0.0, help="N m/s; 0: no rate limit")
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("franka.json"))
    args = parser.parse_args()
    cases = []
    for i, name in enumerate(args.controllers.split(",")):
        host = f"127.0.{os.getpid() % 250 + 1}.{i + 1}"
        with tempfile.TemporaryDirectory() as folder, Simulator(host, "paper") as sim:
            timing = drive(DriveConfig(host, name, "paper", torque_rate_Nm_s=args.torque_rate or None),
                           Path(folder) / "out")
        sim_to_sim = timing.get("simulated", {})
        case = {"controller": name, "payloads_applied": sim.payloads, **timing,
                "aims": {"completed": timing["status"] == "completed",
                         "rest_below_mm": max(timing["rest_errors_mm"]) < REST_MM,
                         "commanded_fraction": timing["commanded_fraction"] >= SUCCESS,
                         "step_p99_fraction": timing["controller_step_us"]["p99"] <= STEP_FRACTION * 1e3}}
        print(f"{name}: {timing['status']}, rest [mm] {[round(e, 4) for e in timing['rest_errors_mm']]}, "
              f"commanded {timing['commanded_fraction']:.4f}, step p50/p99 {timing['controller_step_us']['p50']:.0f}/"
              f"{timing['controller_step_us']['p99']:.0f} us, compute p99 {timing['compute_us']['p99']:.0f} us, "
              f"readOnce p50 {timing['libfranka_read_us']['p50']:.0f} us; sim-to-sim max "
              f"{sim_to_sim.get('max_tip_error_difference_mm')} mm")
        cases.append(case)
    args.out.write_text(json.dumps({"date": date.today().isoformat(), "machine": platform.platform(),
                                    "cpus": os.cpu_count(), "torque_rate_Nm_s": args.torque_rate or None,
                                    "cases": cases}, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
