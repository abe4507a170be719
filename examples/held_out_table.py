"""The held-out tables of examples/study-random-arms.toml (docs/SWEEPS.md, "Arms nobody tuned for"),
from the folder its sweep wrote:

    nnsmc sweep examples/study-random-arms.toml --out results/study-random-arms --yes
    python examples/held_out_table.py results/study-random-arms

Per controller: the share of runs that completed, that rest within 0.1 mm in every phase (the
paper's static aim, metrics.SETTLING_TOLERANCE_M) and within 1 mm (metrics.AIM_M), then the same per
joint count; Markdown on stdout.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from nnsmc.analysis.metrics import AIM_M, SETTLING_TOLERANCE_M
from nnsmc.model.random_arms import random_arm

CONTROLLERS = ("cnnsmc", "dnnsmc", "scnnsmc", "sdnnsmc", "pd", "ctc", "smc", "adaptive")


def shares(table: pd.DataFrame) -> pd.DataFrame:
    """The table with its arm's joint count and whether each run completed and rested within the aims."""
    joints = {seed: random_arm(int(seed)).n_joints for seed in table["robot.seed"].unique()}
    rest_mm = table[[c for c in table.columns if c.startswith("phase_steady_state_error_mm_")]].max(axis=1)
    completed = ~table["diverged"] & (table["error"] == "")
    return table.assign(joints=table["robot.seed"].map(joints), completed=completed,
                        rest_tolerance=completed & (rest_mm <= 1e3 * SETTLING_TOLERANCE_M),
                        rest_aim=completed & (rest_mm <= 1e3 * AIM_M))


def markdown(table: pd.DataFrame) -> str:
    t = shares(table)
    names = [c for c in CONTROLLERS if c in set(t.controller)]
    lines = [f"{t['robot.seed'].nunique()} distinct arms in {len(t[t.controller == names[0]])} draws.", "",
             "| controller | runs | completed | rest within 0.1 mm, every phase | within 1 mm | "
             "median PTP peak of the completed [mm] |", "|---|---|---|---|---|---|"]
    for name in names:
        g = t[t.controller == name]
        lines.append(f"| {name} | {len(g)} | {g.completed.mean():.0%} | {g.rest_tolerance.mean():.0%} | "
                     f"{g.rest_aim.mean():.0%} | {g.loc[g.completed, 'ptp_peak_error_mm'].median():.3g} |")
    counts = sorted(t.joints.unique())
    lines += ["", "Completed / within 0.1 mm / within 1 mm, %, by joint count (arms drawn):", "",
              "| controller | " + " | ".join(f"{n} joints ({len(t[(t.joints == n) & (t.controller == names[0])])})"
                                          for n in counts) + " |", "|---|" + "---|" * len(counts)]
    for name in names:
        cells = []
        for n in counts:
            g = t[(t.controller == name) & (t.joints == n)]
            cells.append(f"{100 * g.completed.mean():.0f} / {100 * g.rest_tolerance.mean():.0f} / "
                         f"{100 * g.rest_aim.mean():.0f}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="the sweep's --out folder (it holds sweep.parquet)")
    print(markdown(pd.read_parquet(parser.parse_args().folder / "sweep.parquet")))
