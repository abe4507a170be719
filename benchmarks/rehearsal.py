"""Rehearsal timing (docs/PERFORMANCE.md, docs/REALTIME.md): 10^5 periods at 500 Hz over UDP and
shared memory without injected faults, the same at 1 kHz and at 500 Hz under --load, then the 25 s
`paper` scenario rehearsed on each transport beside its in-process run.

    python benchmarks/rehearsal.py [--periods N] [--controller NAME] [--idle-poll | --spin] [--out FILE.json]

About 18 minutes with the defaults (the runs are in real time). Every run asks for the real-time
settings and reports which were granted; --idle-poll keeps the rehearsal's CPU from halting, --spin
makes both processes busy-wait on CPUs of their own (docs/REALTIME.md; with --spin the --load case
needs a third CPU and is left out on a machine of two).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

from nnsmc.realtime.rehearsal import RehearsalConfig, rehearse

LATENCY_P99_US, LATENCY_P999_US, MISS_FRACTION = 200.0, 1000.0, 1e-4
STEADY_MM, PTP_FRACTION = 0.1, 0.10
TIMING_KEYS = ("periods", "status", "message", "latency_us", "period_error_us", "wake_up_lateness_us",
               "controller_compute_us",
               "deadline_misses", "deadline_miss_fraction", "max_consecutive_misses", "lost_packets",
               "late_replies", "plant_overruns", "realtime_settings")


def _case(label: str, controller: str, transport: str, rate_hz: float, periods: int | None, load: bool,
          idle_poll: bool, spin: bool) -> dict:
    duration = None if periods is None else periods / rate_hz
    scenario = "paper" if duration is None or duration > 20.5 else "hold"
    config = RehearsalConfig(controller=controller, scenario=scenario, duration_s=duration, rate_hz=rate_hz,
                             transport=transport, load=load, idle_poll=idle_poll, spin=spin)
    started = time.monotonic()
    with tempfile.TemporaryDirectory() as out:
        timing = rehearse(config, Path(out))
    wall = time.monotonic() - started
    row = {"case": label, "transport": transport, "rate_hz": rate_hz, "load": load, "idle_poll": idle_poll,
           "spin": spin, "scenario": scenario,
           "wall_s": wall, **{k: timing[k] for k in TIMING_KEYS}, "metrics": timing["metrics"]}
    print(f"{label:>22} {transport}: {timing['status']}, latency p99 {timing['latency_us']['p99']:.0f} us, "
          f"misses {timing['deadline_misses']}, {wall:.0f} s", file=sys.stderr, flush=True)
    return row


def _timing_verdict(row: dict) -> dict:
    lat = row["latency_us"]
    return {"latency_p99": lat["p99"] is not None and lat["p99"] <= LATENCY_P99_US,
            "latency_p999": lat["p999"] is not None and lat["p999"] <= LATENCY_P999_US,
            "misses": row["deadline_miss_fraction"] <= MISS_FRACTION}


def _accuracy_verdict(row: dict) -> dict:
    r, i = row["metrics"]["rehearsed"], row["metrics"]["in_process"]
    steady = abs(r["steady_state_error_mm"] - i["steady_state_error_mm"])
    ptp = abs(r["ptp_peak_error_mm"] - i["ptp_peak_error_mm"]) / i["ptp_peak_error_mm"]
    return {"steady_state_difference_mm": steady, "ptp_peak_relative_difference": ptp,
            "steady_state": steady <= STEADY_MM, "ptp_peak": ptp <= PTP_FRACTION}


def _markdown(rows: list[dict]) -> str:
    lines = ["| case | transport | periods | status | latency p50 / p99 / p99.9 / max [us] | period error p50 / p99 / "
             "p99.9 / max [us] | misses (longest run) | wall [s] |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lat = " / ".join(f"{r['latency_us'][k]:.0f}" for k in ("p50", "p99", "p999", "max"))
        per = " / ".join(f"{r['period_error_us'][k]:.0f}" for k in ("p50", "p99", "p999", "max"))
        lines.append(f"| {r['case']} | {r['transport']} | {r['periods']} | {r['status']} | {lat} | {per} | "
                     f"{r['deadline_misses']} ({r['max_consecutive_misses']}) | {r['wall_s']:.0f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--periods", type=int, default=100_000)
    parser.add_argument("--controller", default="cnnsmc")
    waiting = parser.add_mutually_exclusive_group()
    waiting.add_argument("--idle-poll", action="store_true", help="Keep the rehearsal's CPU from halting.")
    waiting.add_argument("--spin", action="store_true", help="Both processes busy-wait, each on a CPU of its own.")
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("rehearsal.json"))
    args = parser.parse_args()
    started = time.monotonic()
    cases = [("500 Hz", 500.0, False), ("1 kHz", 1000.0, False)]
    if not args.spin or len(os.sched_getaffinity(0)) > 2:
        cases.append(("500 Hz, --load", 500.0, True))
    rows = [_case(label, args.controller, transport, rate, args.periods, load, args.idle_poll, args.spin)
            for label, rate, load in cases for transport in ("udp", "shm")]
    paper = [_case("paper, 25 s, 500 Hz", args.controller, transport, 500.0, None, False, args.idle_poll, args.spin)
             for transport in ("udp", "shm")]
    report = {"date": date.today().isoformat(), "python": platform.python_version(), "machine": platform.machine(),
              "controller": args.controller, "idle_poll": args.idle_poll, "spin": args.spin,
              "total_wall_s": time.monotonic() - started,
              "timing": [{**r, "verdict": _timing_verdict(r)} for r in rows],
              "paper": [{**r, "verdict": {**_timing_verdict(r), **_accuracy_verdict(r)}} for r in paper]}
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    print(_markdown(rows + paper))
    for r in report["paper"]:
        v, m = r["verdict"], r["metrics"]
        print(f"paper over {r['transport']}: steady-state {m['rehearsed']['steady_state_error_mm']:.4f} mm rehearsed, "
              f"{m['in_process']['steady_state_error_mm']:.4f} mm in-process; PTP peak "
              f"{m['rehearsed']['ptp_peak_error_mm']:.3f} / {m['in_process']['ptp_peak_error_mm']:.3f} mm "
              f"({100 * v['ptp_peak_relative_difference']:.2f} %)")
    print(f"wrote {args.out} ({report['total_wall_s']:.0f} s)")


if __name__ == "__main__":
    main()
