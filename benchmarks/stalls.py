"""The machine's floor for a real-time rehearsal (docs/PERFORMANCE.md, "The machine's floor"): on each
of the given CPUs a process pinned there does nothing but read the monotonic clock for D seconds and
records every gap between two readings above 0.2 ms (the loop itself takes well under 1 µs). Such a
gap is time the process was not running: the kernel, an interrupt, or the host of a virtual machine
took the CPU. A rehearsal's plant or controller stalled that long misses its period whatever its
code, so the gaps longer than a period bound the deadline misses from below.

    python benchmarks/stalls.py [--cpus 0,1] [--seconds S] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import gc
import json
import multiprocessing
import os
import platform
import time
from pathlib import Path

import numpy as np

THRESHOLD_NS = 200_000
RATES_HZ = (500, 1000)


def spin(cpu: int, seconds: float, queue) -> None:
    """Read the clock on `cpu` for `seconds`; put (cpu, gaps in ns) on the queue."""
    os.sched_setaffinity(0, {cpu})
    gc.disable()
    clock = time.perf_counter_ns
    gaps = []
    end = clock() + int(seconds * 1e9)
    previous = clock()
    while previous < end:
        now = clock()
        if now - previous > THRESHOLD_NS:
            gaps.append(now - previous)
        previous = now
    queue.put((cpu, gaps))


def summary(gaps_ns: list[int], seconds: float) -> dict:
    gaps_ms = np.array(gaps_ns, dtype=float) / 1e6
    out = {"gaps_over_0.2ms": len(gaps_ms), "gaps_over_1ms": int(np.sum(gaps_ms > 1.0)),
           "gaps_over_2ms": int(np.sum(gaps_ms > 2.0)), "gaps_over_5ms": int(np.sum(gaps_ms > 5.0)),
           "max_ms": float(gaps_ms.max(initial=0.0)), "stalled_fraction": float(gaps_ms.sum() / 1e3 / seconds)}
    for rate in RATES_HZ:
        # periods of 10^5 that a gap longer than one period costs at least, at this rate
        out[f"misses_floor_{rate}hz"] = float(np.sum(gaps_ms > 1e3 / rate) / (seconds * rate))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cpus", default=",".join(str(c) for c in sorted(os.sched_getaffinity(0))),
                        help="the CPUs to spin on at once (default: every CPU this process may use)")
    parser.add_argument("--seconds", type=float, default=120.0)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    allowed = os.sched_getaffinity(0)
    try:
        cpus = [int(c) for c in args.cpus.split(",")]
    except ValueError:
        parser.error(f"--cpus takes CPU numbers separated by commas, got {args.cpus!r}")
    if not set(cpus) <= allowed or args.seconds <= 0:
        parser.error(f"--cpus must be among {sorted(allowed)} and --seconds positive")
    context = multiprocessing.get_context("fork")
    queue = context.Queue()
    workers = [context.Process(target=spin, args=(c, args.seconds, queue)) for c in cpus]
    for w in workers:
        w.start()
    results = dict(queue.get() for _ in workers)
    for w in workers:
        w.join()
    rows = {cpu: summary(gaps, args.seconds) for cpu, gaps in sorted(results.items())}
    print(f"{len(cpus)} CPU(s) spinning at once for {args.seconds:.0f} s; gaps in the clock readings:")
    for cpu, row in rows.items():
        print(f"  CPU {cpu}: >0.2 ms {row['gaps_over_0.2ms']}, >1 ms {row['gaps_over_1ms']}, "
              f">2 ms {row['gaps_over_2ms']}, >5 ms {row['gaps_over_5ms']}, longest {row['max_ms']:.1f} ms, "
              f"stalled {100 * row['stalled_fraction']:.2f} % of the time; deadline misses at least "
              + ", ".join(f"{100 * row[f'misses_floor_{r}hz']:.3f} % at {r} Hz" for r in RATES_HZ))
    if args.out:
        args.out.write_text(json.dumps({"date": time.strftime("%Y-%m-%d %H:%M"), "system": platform.platform(),
                                        "cpus": cpus, "seconds": args.seconds,
                                        "threshold_ms": THRESHOLD_NS / 1e6,
                                        "rows": {str(c): r for c, r in rows.items()}}, indent=2) + "\n")
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
