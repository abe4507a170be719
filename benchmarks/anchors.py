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
   the CPU, with the largest torque difference over the steps;
5. the Gymnasium environment's step against Gymnasium's own MuJoCo environments `Reacher-v5` and
   `Pusher-v5`, random actions.

Each call is timed in blocks of CALLS calls, the two sides alternated ROUNDS times; the median block
gives a call's time, and the ratio is nnsmc's time over the anchor's (above 1: nnsmc is slower). The
largest difference of the two sides' results is given beside each call (the same arm, the same state).

    python benchmarks/anchors.py [--robots direct-drive,panda,ur5] [--rounds 7] [--sections LIST]
                                 [--against REV] [--out FILE.json] [--baseline FILE.json]

writes FILE.json and beside it FILE.md, the tables (default, when every section runs: benchmarks/anchors.json
and .md; a subset is only printed unless --out is given), and says
which ratio became worse by more than 10 % than in the baseline (default: the committed anchors.json,
read before it is overwritten). Sections 4 and 5 need the `bench` extra (torch, Gymnasium's MuJoCo
environments): `pip install -e ".[bench]"`; without it they are skipped unless --sections names them.

The measurement is the package's (nnsmc/studies/anchors, which `nnsmc bench --anchors` runs too); this
script runs every arm and more rounds, times an earlier revision's calls (--against, with against.py), and
writes the committed anchors.json and anchors.md.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import mujoco
import pinocchio as pin

import nnsmc
from nnsmc.errors import ConfigError
from nnsmc.studies.anchors.report import against_baseline, comparison, markdown, read_baseline
from nnsmc.studies.anchors.run import SECTIONS, parse_sections, run_anchors, runnable

HERE = Path(__file__).resolve().parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="direct-drive,panda,ur5")
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--sections", help=f"some of {','.join(SECTIONS)} (default: all)")
    parser.add_argument("--against", metavar="REV", help="time this earlier revision's calls too")
    parser.add_argument("--out", type=Path, help="default: anchors.json here, when every section runs")
    parser.add_argument("--baseline", type=Path, default=HERE / "anchors.json")
    args = parser.parse_args()
    try:
        sections, note = runnable(parse_sections(args.sections or ",".join(SECTIONS)), asked=bool(args.sections))
        baseline = read_baseline(args.baseline) if args.baseline.exists() else {}
    except ConfigError as exc:
        parser.error(str(exc))
    if note:
        print(note, file=sys.stderr)
    robots = [nnsmc.builtin_robot(name) for name in args.robots.split(",")]
    before = None
    if args.against:
        from against import export

        sha, before = export(args.against)
    report = run_anchors(robots, sections, args.rounds, before=before)
    if before is not None:
        report["against"] = sha[:7]
    load = ", ".join(f"{x:.1f}" for x in report["load_average"])
    table = f"Measured {report['date']} ({report['rounds']} rounds, Pinocchio {pin.__version__}, MuJoCo " \
            f"{mujoco.__version__}, load average {load} at the start; `python benchmarks/anchors.py " \
            f"--sections {','.join(sections)}{' --against ' + args.against if args.against else ''}`):\n\n" \
            f"{markdown(report)}\n"
    out = args.out or (HERE / "anchors.json" if set(sections) == set(SECTIONS) else None)
    if out is not None:
        out.write_text(json.dumps(report, indent=2) + "\n")
        out.with_suffix(".md").write_text(table)
    print(table)
    print(comparison(against_baseline(report, baseline, args.baseline.name)))


if __name__ == "__main__":
    main()
