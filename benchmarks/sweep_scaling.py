"""Sweep throughput, measured in one run (docs/PERFORMANCE.md, "Sweeps"):

1. a 1,000-run sweep of the `paper` scenario (4 controllers x 250 seeds) on a local pool of 1 and
   of 2 worker processes: wall time and the speed-up;
2. the per-run overhead of the Dask path against the local pool: the same sweep of 600 short runs
   on a local pool of 2 processes and on a LocalCluster of 2 single-threaded worker processes,
   after a warm-up, three times each (the median is compared).

    python benchmarks/sweep_scaling.py [--out FILE.json] [--seeds 250]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
from distributed import LocalCluster

from nnsmc.studies.sweeps.executors import DaskCluster, LocalPool
from nnsmc.studies.sweeps.run import run_sweep
from nnsmc.studies.sweeps.spec import Sweep

CONTROLLERS = ["cnnsmc", "dnnsmc", "scnnsmc", "sdnnsmc"]


def timed_sweep(sweep: Sweep, executor) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        outcome = run_sweep(sweep, Path(tmp) / "out", executor, max_runs=10**6)
        wall = time.perf_counter() - t0
    runs = len(outcome.table)
    return {"runs": runs, "failed": outcome.failed, "wall_s": wall,
            "mean_run_wall_s": float(outcome.table["wall_s"].mean())}


def overhead_per_run(entry: dict, workers: int) -> float:
    """Wall time per run per worker beyond the runs' own wall time."""
    return entry["wall_s"] * workers / entry["runs"] - entry["mean_run_wall_s"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--seeds", type=int, default=250)
    args = parser.parse_args()
    report: dict = {}

    paper = Sweep.from_dict({"base": {"controller": "cnnsmc"},
                             "grid": {"controller": CONTROLLERS, "seed": list(range(args.seeds))}})
    for workers in (1, 2):
        pool = LocalPool(workers)
        report[f"paper_{workers}_workers"] = timed_sweep(paper, pool)   # worker start-up included
        pool.close()
        print(workers, report[f"paper_{workers}_workers"], flush=True)
    report["speed_up_1_to_2"] = report["paper_1_workers"]["wall_s"] / report["paper_2_workers"]["wall_s"]

    short = Sweep.from_dict({"base": {"controller": "dnnsmc", "scenario": {"name": "hold", "duration_s": 0.5}},
                             "grid": {"seed": list(range(600))}})
    pool = LocalPool(2)
    timed_sweep(short, pool)                            # workers load the kernels once
    local = [timed_sweep(short, pool) for _ in range(3)]
    pool.close()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        executor = DaskCluster(cluster.scheduler_address)
        timed_sweep(short, executor)
        dask = [timed_sweep(short, executor) for _ in range(3)]
        executor.close()
    for key, entries in (("short_local_pool", local), ("short_dask", dask)):
        overheads = [overhead_per_run(e, 2) for e in entries]
        report[key] = {"runs": entries[0]["runs"], "repeats": len(entries), "wall_s": [e["wall_s"] for e in entries],
                       "overhead_per_run_s": overheads, "median_overhead_per_run_s": float(np.median(overheads))}
    report["dask_to_local_overhead"] = (report["short_dask"]["median_overhead_per_run_s"]
                                        / report["short_local_pool"]["median_overhead_per_run_s"])
    text = json.dumps(report, indent=2)
    print(text)
    if args.out is not None:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
