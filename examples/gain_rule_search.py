"""The search behind the default-gain rule's learning rates (controllers/gain_rule.py; docs/TUNING.md,
"The default-gain rule"): one law, with the rule as it stands or with candidate constants, on the
generated arms of the tuning seeds, mismatched: the 64 draws of examples/study-gain-rule-eta.toml.

    python examples/gain_rule_search.py dnnsmc                                  # the rule as it stands
    python examples/gain_rule_search.py dnnsmc --eta-fraction 0.3 --kappa-power 1.5
    python examples/gain_rule_search.py scnnsmc --rate-per-inertia
    python examples/gain_rule_search.py adaptive --f-fraction 1

A candidate is set in gain_rule's tables for this process and its (forked) workers, which then build
every controller as nnsmc does. Prints, as examples/held_out_table.py does for the held-out study, the
share of runs that completed, that rest within 0.1 mm in every phase and within 1 mm, overall and per
joint count (Markdown), then the status of `paper` (seed 0) on every built-in arm, the condition a
candidate must meet. About 30 s a candidate on 2 cores, the kernels compiled.
"""

from __future__ import annotations

import argparse
import multiprocessing
from pathlib import Path

import pandas as pd
from held_out_table import markdown
from tqdm import tqdm

import nnsmc
from nnsmc.analysis import metrics
from nnsmc.controllers import gain_rule
from nnsmc.studies.sweeps.runner import run_one
from nnsmc.studies.sweeps.spec import Run, Sweep

TUNING_STUDY = Path(__file__).with_name("study-gain-rule-eta.toml")
LAWS = ("cnnsmc", "dnnsmc", "scnnsmc", "sdnnsmc", "adaptive")


def tuning_draws() -> tuple[dict, list[dict]]:
    """The tuning study's base experiment and its random draws (arm seed and mismatch), once each."""
    sweep = Sweep.from_toml(TUNING_STUDY)
    first = sweep.runs()[0].values
    draws = [{name: run.values[name] for name in sweep.random_axes} for run in sweep.runs()
             if all(run.values[axis] == first[axis] for axis in sweep.grid)]
    return sweep.base, draws


def set_candidate(law: str, args: argparse.Namespace) -> None:
    if args.eta_fraction is not None:
        gain_rule.ETA_FRACTION[law] = args.eta_fraction
    if args.kappa_power is not None:
        gain_rule.KAPPA_POWER[law] = args.kappa_power
    if args.rate_per_inertia is not None:
        others = tuple(name for name in gain_rule.RATE_PER_INERTIA if name != law)
        gain_rule.RATE_PER_INERTIA = (*others, law) if args.rate_per_inertia else others
    if args.f_fraction is not None:
        gain_rule.F_FRACTION = args.f_fraction


def _run(job: tuple[dict, Run]) -> dict:
    return run_one(*job)


def _built_in(job: tuple[str, str]) -> str:
    """The outcome of `paper`, seed 0, of the law on a built-in arm, and its worst rest error (mm)."""
    law, arm = job
    robot = nnsmc.builtin_robot(arm)
    result = nnsmc.simulate(robot, nnsmc.make_controller(law, robot, 0), nnsmc.scenario("paper", robot=robot))
    summary = metrics.summary(result, robot.torque_limits_Nm)
    return f"{arm} {summary['outcome']} ({summary['steady_state_error_mm']:.3g} mm)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("law", choices=LAWS)
    parser.add_argument("--eta-fraction", type=float, help="ETA_FRACTION of the law (NNSMC)")
    parser.add_argument("--kappa-power", type=float, help="KAPPA_POWER of the law (NNSMC)")
    parser.add_argument("--rate-per-inertia", action=argparse.BooleanOptionalAction,
                        help="the law in RATE_PER_INERTIA or not (NNSMC)")
    parser.add_argument("--f-fraction", type=float, help="F_FRACTION (adaptive)")
    parser.add_argument("--workers", type=int, default=min(2, multiprocessing.cpu_count()))
    args = parser.parse_args()
    set_candidate(args.law, args)
    base, draws = tuning_draws()
    jobs = [(base, Run(i, {**draw, "controller": args.law})) for i, draw in enumerate(draws)]
    with multiprocessing.get_context("fork").Pool(args.workers) as pool:
        rows = list(tqdm(pool.imap(_run, jobs), total=len(jobs), unit="run"))
        built_in = pool.map(_built_in, [(args.law, arm) for arm in nnsmc.robot_names()])
    print(markdown(pd.DataFrame(rows)))
    print(f"\n`paper` on the built-in arms: {', '.join(built_in)}.")


if __name__ == "__main__":
    main()
