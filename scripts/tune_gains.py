"""How the "tuned" gain presets were found: coordinate search over D and eta, per controller.

Each candidate runs the whole `paper` scenario (the PTP move and four load changes) once per seed
of --seeds (initial weights); its score is the worst over those seeds. Score of one run (lower is
better, mm and s): PTP peak + largest load-change peak + 5 x (sum of settling times, 10 s for a phase
that does not settle) + 20 x (seconds at a torque limit), and 10^4 for a run that diverges. Coordinate descent from the start given: each of d_1..3, eta_1..3 in turn is multiplied by
1/4, 1/2, 2 and 4 (the four runs in parallel), and the best of them is kept if it improves the score;
sweeps over the six coordinates repeat until one improves nothing or --sweeps is reached. Kp and Kv
stay the paper's.

    python scripts/tune_gains.py cnnsmc --d 240 92 320 --eta 3.5e-7 7e-7 7e-7 --seeds 0 1 2
"""

from __future__ import annotations

import argparse
import json
import math
from multiprocessing import Pool

import nnsmc
from nnsmc import metrics

FACTORS = (0.25, 0.5, 2.0, 4.0)


def score(name: str, gains: dict, seed: int) -> tuple[float, dict]:
    robot = nnsmc.default_robot()
    scen = nnsmc.scenario("paper")
    ctrl = nnsmc.make_controller(name, robot, seed=seed, **gains)
    res = nnsmc.simulate(robot, ctrl, scen, seed=seed)
    s = metrics.summary(res, robot.torque_limits_Nm)
    if s["diverged"]:
        return 1e4, s
    settle = [s["ptp_settling_time_s"], *s["load_settling_time_s"]]
    total = (s["ptp_peak_error_mm"] + max(s["load_peak_error_mm"])
             + 5.0 * sum(10.0 if x is None else x for x in settle) + 20.0 * sum(s["saturation_time_s"]))
    return total, s


def _run(args):
    name, gains, seed = args
    value, s = score(name, gains, seed)
    return value, {"seed": seed, **{k: s[k] for k in ("ptp_peak_error_mm", "load_peak_error_mm",
                                                      "ptp_settling_time_s", "load_settling_time_s",
                                                      "phase_steady_state_error_mm", "saturation_time_s")}}


def evaluate(pool, name: str, candidates: list[dict], seeds: list[int]) -> list[tuple[float, dict, dict]]:
    """(worst score over the seeds, gains, details of the worst run) for each candidate."""
    runs = pool.map(_run, [(name, g, seed) for g in candidates for seed in seeds])
    out = []
    for i, gains in enumerate(candidates):
        value, info = max(runs[i * len(seeds):(i + 1) * len(seeds)], key=lambda r: r[0])
        out.append((value, gains, info))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("controller")
    parser.add_argument("--d", type=float, nargs=3)
    parser.add_argument("--eta", type=float, nargs=3)
    parser.add_argument("--sweeps", type=int, default=2)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    ctrl = nnsmc.make_controller(args.controller)
    best = {"d": list(args.d or ctrl.options.d), "eta": list(args.eta or ctrl.options.eta)}
    with Pool(args.workers) as pool:
        best_value, _, best_info = evaluate(pool, args.controller, [best], args.seeds)[0]
        print(json.dumps({"start": best, "score": best_value, **best_info}), flush=True)
        for _ in range(args.sweeps):
            improved = False
            for key in ("d", "eta"):
                for k in range(3):
                    candidates = []
                    for f in FACTORS:
                        g = {"d": list(best["d"]), "eta": list(best["eta"])}
                        g[key][k] *= f
                        candidates.append(g)
                    value, gains, info = min(evaluate(pool, args.controller, candidates, args.seeds),
                                             key=lambda o: o[0])
                    if value < best_value - 1e-9 and not math.isnan(value):
                        best_value, best, best_info, improved = value, gains, info, True
                        print(json.dumps({"best": best, "score": best_value, **best_info}), flush=True)
            if not improved:
                break
    print(json.dumps({"final": best, "score": best_value, **best_info}))


if __name__ == "__main__":
    main()
