"""This checkout's speed against an earlier revision's, both imported into one process and timed in
alternation (docs/PERFORMANCE.md, "Against an earlier revision"). On a shared machine whose speed
moves by up to 2x between processes a minute apart, only such paired figures resolve a change of
10 %. For each controller, on the same arm and the `paper` scenario:

1. the whole run on the analytic plant (and with --mujoco on the MuJoCo plant), the two revisions
   alternated `--rounds` times: median wall time of each, and the median and range of the paired
   ratios (earlier wall / this wall: above 1 is faster now);
2. `ctrl.step` called from Python on the measurements recorded in the earlier revision's run, in
   blocks of 200 calls, the two alternated `--blocks` times: median time a call of each and the
   median paired difference;
3. the largest difference between the two records' joint angles (0 where they are equal bit for bit).

The earlier revision's `src/nnsmc` is exported from git once into the kernel cache folder as the
package `nnsmc_before` (its modules import one another relatively), so its kernels are compiled once
and cached like this checkout's. Revisions from aef11f5 on export the names used here.

    python benchmarks/against.py REV [--robot NAME] [--controllers LIST] [--rounds N] [--blocks N]
                                     [--mujoco] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import importlib
import io
import json
import platform
import re
import subprocess
import sys
import tarfile
import time
from functools import partial
from pathlib import Path

import numpy as np

import nnsmc
from nnsmc._jit import _cache_dir
from nnsmc.studies.anchors.timing import wall

PACKAGE = "nnsmc_before"
SERIES = ("q_meas", "qd_meas", "q_ref", "qd_ref", "qdd_ref")
BLOCK = 200
NAMES = ("builtin_robot", "make_controller", "scenario", "simulate", "MuJoCoPlant")   # both revisions have them


def export(rev: str) -> tuple[str, object]:
    """(full commit hash, the package nnsmc_before) of revision `rev` of this repository."""
    repo = Path(__file__).resolve().parents[1]
    git = ["git", "-C", str(repo)]
    sha = subprocess.run([*git, "rev-parse", "--verify", f"{rev}^{{commit}}"], capture_output=True, text=True)
    if sha.returncode != 0:
        sys.exit(f"error: {rev!r} is not a revision of {repo}")
    sha = sha.stdout.strip()
    home = _cache_dir().parent / "before" / sha[:12]
    package = home / PACKAGE
    if not package.is_dir():
        tree = subprocess.run([*git, "archive", sha, "src/nnsmc"], capture_output=True)
        if tree.returncode != 0:
            sys.exit(f"error: {rev} has no src/nnsmc to compare with")
        tree = tree.stdout
        with tarfile.open(fileobj=io.BytesIO(tree)) as archive:
            archive.extractall(home, filter="data")
        (home / "src" / "nnsmc").rename(package)
    absolute = [str(p.relative_to(home)) for p in package.rglob("*.py")
                if re.search(r"^\s*(from|import) nnsmc\b", p.read_text(), re.MULTILINE)]
    if absolute:
        sys.exit(f"error: {rev} imports nnsmc by name in {', '.join(absolute)}: it cannot run beside this checkout")
    sys.path.insert(0, str(home))
    before = importlib.import_module(PACKAGE)
    missing = [name for name in NAMES if not hasattr(before, name)]
    if missing:
        sys.exit(f"error: {rev} has no nnsmc.{', nnsmc.'.join(missing)}: revisions from aef11f5 on can be compared")
    return sha, before


def _alternated(sides: dict, times: int, measure) -> tuple[np.ndarray, np.ndarray]:
    """(before's, now's) measure(callable, i) for i < `times`, the two taking turns at going first."""
    out: dict[str, list[float]] = {"before": [], "now": []}
    for i in range(times):
        for side in ("before", "now") if i % 2 == 0 else ("now", "before"):
            out[side].append(measure(sides[side], i))
    return np.array(out["before"]), np.array(out["now"])


def paired_runs(before, now, rounds: int) -> dict:
    """`rounds` alternations of the two whole runs (zero-argument callables, each run once already)."""
    b, n = _alternated({"before": before, "now": now}, rounds, lambda run, _: wall(run))
    return {"before_wall_s": float(np.median(b)), "now_wall_s": float(np.median(n)),
            "speedup_median": float(np.median(b / n)), "speedup_min": float(np.min(b / n)),
            "speedup_max": float(np.max(b / n))}


def paired_steps(before, now, inputs: list[np.ndarray], blocks: int) -> dict:
    """`blocks` alternations of BLOCK calls of each step on the same recorded inputs."""
    rows = [tuple(series[k] for series in inputs) for k in range(len(inputs[0]))]

    def block(step, i: int) -> float:
        start = i * BLOCK % len(rows)
        t0 = time.perf_counter_ns()
        for k in range(start, start + BLOCK):
            step(*rows[k % len(rows)])
        return (time.perf_counter_ns() - t0) / BLOCK / 1e3

    b, n = _alternated({"before": before, "now": now}, blocks, block)
    return {"before_us": float(np.median(b)), "now_us": float(np.median(n)),
            "difference_us": float(np.median(n - b)), "difference": float(np.median(n - b) / np.median(b))}


def compare(old, name: str, arm: str, rounds: int, blocks: int, mujoco: bool) -> dict:
    """The figures of one controller, the earlier package `old` against nnsmc."""
    sides = {}
    for side, pkg in (("before", old), ("now", nnsmc)):
        robot = pkg.builtin_robot(arm)
        scen = pkg.scenario("paper", robot=robot)
        sides[side] = (pkg, robot, scen, pkg.make_controller(name, robot))
    runs = {side: partial(pkg.simulate, robot, ctrl, scen) for side, (pkg, robot, scen, ctrl) in sides.items()}
    records = {side: run() for side, run in runs.items()}    # the warm-up (kernels compiled or loaded)
    before_q, now_q = records["before"].q, records["now"].q
    common = min(len(before_q), len(now_q))     # the samples both runs reached
    row = {"controller": name, "engine": records["now"].meta["engine"], "duration_s": sides["now"][2].duration_s,
           "max_q_difference_rad": float(np.nanmax(np.abs(before_q[:common] - now_q[:common]), initial=0.0)),
           "statuses": [records["before"].meta["status"], records["now"].meta["status"]],
           "analytic": paired_runs(runs["before"], runs["now"], rounds)}
    inputs = [np.ascontiguousarray(getattr(records["before"], series)) for series in SERIES]
    for _, _, _, ctrl in sides.values():
        ctrl.step(*(series[0] for series in inputs))    # its kernel compiled or loaded, outside the timing
        ctrl.reset()
    row["step"] = paired_steps(sides["before"][3].step, sides["now"][3].step, inputs, blocks)
    if mujoco:
        on_mujoco = {side: partial(pkg.simulate, robot, ctrl, scen,
                                   plant=pkg.MuJoCoPlant(robot.with_payload(scen.initial_payload)))
                     for side, (pkg, robot, scen, ctrl) in sides.items()}
        for run in on_mujoco.values():
            run()                                                 # the warm-up
        row["mujoco"] = paired_runs(on_mujoco["before"], on_mujoco["now"], max(rounds // 2, 3))
    return row


def line(row: dict) -> str:
    a, s, duration = row["analytic"], row["step"], row["duration_s"]
    text = (f"| {row['controller']} | {duration / a['before_wall_s']:.0f}x | {duration / a['now_wall_s']:.0f}x | "
            f"{a['speedup_median']:.2f} ({a['speedup_min']:.2f}-{a['speedup_max']:.2f}) | {s['before_us']:.2f} | "
            f"{s['now_us']:.2f} | {s['difference_us']:+.2f} ({100 * s['difference']:+.0f} %) |")
    if "mujoco" in row:
        m = row["mujoco"]
        text += f" {m['speedup_median']:.2f} ({m['speedup_min']:.2f}-{m['speedup_max']:.2f}) |"
    return text + f" {row['max_q_difference_rad']:.1e} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rev", help="the earlier revision (a commit, tag or branch of this repository)")
    parser.add_argument("--robot", default=nnsmc.default_robot().name, help="a built-in arm both revisions have")
    parser.add_argument("--controllers", default="pd,cnnsmc,dnnsmc,scnnsmc,sdnnsmc,ctc,smc,adaptive")
    parser.add_argument("--rounds", type=int, default=11, help="alternations of the whole runs")
    parser.add_argument("--blocks", type=int, default=300, help=f"alternations of {BLOCK} steps")
    parser.add_argument("--mujoco", action="store_true", help="the whole runs on the MuJoCo plant too")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    names = args.controllers.split(",")
    unknown = [name for name in names if name not in nnsmc.controller_names()]
    if unknown or args.robot not in nnsmc.robot_names():
        sys.exit(f"error: unknown {'controller ' + ', '.join(unknown) if unknown else 'robot ' + args.robot}")
    sha, old = export(args.rev)
    header = ("| controller | `paper` before | now | speed-up (range) | step before [µs] | now [µs] | "
              "paired difference |" + (" MuJoCo speed-up (range) |" if args.mujoco else "")
              + " largest difference of q [rad] |")
    print(f"{args.robot}: {sha[:12]} against this checkout, paired in one process\n\n{header}\n"
          + "|---" * header.count(" | ") + "|---|", flush=True)
    rows = []
    for name in names:
        rows.append(compare(old, name, args.robot, args.rounds, args.blocks, args.mujoco))
        print(line(rows[-1]), flush=True)
    if args.out:
        args.out.write_text(json.dumps({"date": time.strftime("%Y-%m-%d %H:%M"), "before": sha,
                                        "python": platform.python_version(), "robot": args.robot,
                                        "rounds": args.rounds, "blocks": args.blocks, "rows": rows}, indent=2) + "\n")
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
