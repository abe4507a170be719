"""Is the comparison with the baselines fair? The same random-search budget for every controller.

For each registered controller: `--samples` random draws of one factor per tuned gain (the options
of tune_gains.TUNED), log-uniform in [1/4, 4], each applied to the controller's whole preset vector
(`gain_scale` axes of a sweep), plus the preset itself; every candidate runs the `paper` scenario on
weight seeds 0, 1, 2 and is scored as in tune_gains.py (worst over the seeds). If a baseline's best
draw beat its preset by much more than the neural-network controllers' best draws beat theirs, the
presets would not have had equal effort. Prints a Markdown table, and a second one with the seed-0
headline figures (`paper` largest load peak / steady-state error, `circle` RMS error) of the preset
and of the better of preset and best draw, to show whether the comparison's conclusions depend on
the tuning; the sweeps land in --out (a rerun into it reuses them).

    python scripts/tuning_fairness.py [--samples 30] [--out results/tuning-fairness]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from nnsmc.controllers import controller_names
from nnsmc.sweeps.executors import LocalPool
from nnsmc.sweeps.run import run_sweep
from nnsmc.sweeps.runner import run_one
from nnsmc.sweeps.spec import Run, Sweep
from tune_gains import TUNED, run_score

SEEDS = [0, 1, 2]


def _lists(row: pd.Series, prefix: str) -> list:
    columns = sorted((c for c in row.index if c.startswith(prefix + "_") and c[len(prefix) + 1:].isdigit()),
                     key=lambda c: int(c[len(prefix) + 1:]))
    return [None if pd.isna(row[c]) else row[c] for c in columns]


def row_score(row: pd.Series) -> float:
    if row["error"] or row["diverged"]:
        return 1e4
    return run_score({"diverged": False, "ptp_peak_error_mm": row["ptp_peak_error_mm"],
                      "ptp_settling_time_s": None if pd.isna(row["ptp_settling_time_s"]) else row["ptp_settling_time_s"],
                      "load_peak_error_mm": _lists(row, "load_peak_error_mm"),
                      "load_settling_time_s": _lists(row, "load_settling_time_s"),
                      "saturation_time_s": _lists(row, "saturation_time_s")})


def headline(name: str, values: dict) -> str:
    """Seed 0 with these gain factors: `paper` largest load peak / steady-state error; `circle` RMS (mm)."""
    paper = run_one({"controller": name}, Run(0, values))
    circle = run_one({"controller": name, "scenario": {"name": "circle"}}, Run(0, values))
    loads = [v for k, v in paper.items() if k.startswith("load_peak_error_mm_")]
    state = "" if not paper["error"] else " (diverged)"
    return f"{max(loads):.3g} / {paper['steady_state_error_mm']:.2g}{state}; {circle['rms_error_mm']:.3g}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=30)
    parser.add_argument("--out", type=Path, default=Path("results/tuning-fairness"))
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    pool = LocalPool(args.workers)
    lines = ["| controller | preset score | best of the random draws | factors of the best draw | change |",
             "|---|---|---|---|---|"]
    effect = ["| controller | preset | better of preset and best draw |", "|---|---|---|"]
    try:
        for name in controller_names():
            gains = {f"gain_scale.{g}": {"loguniform": [0.25, 4.0]} for g in TUNED[name]}
            preset = Sweep.from_dict({"base": {"controller": name}, "grid": {"seed": SEEDS}})
            drawn = Sweep.from_dict({"base": {"controller": name}, "grid": {"seed": SEEDS},
                                     "random": {"samples": args.samples, "seed": 1, "axes": gains}})
            base = run_sweep(preset, args.out / f"{name}-preset", pool).table
            table = run_sweep(drawn, args.out / f"{name}-random", pool).table
            preset_score = max(row_score(r) for _, r in base.iterrows())
            table["score"] = [row_score(r) for _, r in table.iterrows()]
            worst = table.groupby(list(gains))["score"].max().sort_values()
            best_factors, best_score = worst.index[0], worst.iloc[0]
            factors = ", ".join(f"{g.split('.', 1)[1]} x{f:.2f}" for g, f in
                                zip(gains, best_factors if isinstance(best_factors, tuple) else (best_factors,)))
            lines.append(f"| {name} | {preset_score:.1f} | {best_score:.1f} | {factors} | "
                         f"{(best_score - preset_score) / preset_score:+.0%} |")
            print(lines[-1], flush=True)
            chosen = dict(zip(gains, best_factors if isinstance(best_factors, tuple) else (best_factors,)))
            effect.append(f"| {name} | {headline(name, {})} | "
                          + (headline(name, chosen) if best_score < preset_score else "the preset") + " |")
    finally:
        pool.close()
    print("\n".join(lines))
    print("\nSeed 0: paper largest load peak / steady-state error; circle RMS error (mm)\n")
    print("\n".join(effect))


if __name__ == "__main__":
    main()
