"""How the "tuned" gains were found: coordinate descent over a controller's gain vectors.

Each candidate runs the whole `paper` scenario (the PTP move and four load changes) once per seed
of --seeds (initial weights); its score is the worst over those seeds. Score of one run (lower is
better, mm and s): PTP peak + largest load-change peak + 5 x (sum of settling times, 10 s for a phase
that does not settle) + 20 x (seconds at a torque limit), and 10^4 for a run that diverges.
Coordinate descent from the start given (default: the controller's current defaults): each element
of each tuned option in turn is multiplied by 1/4, 1/2, 2 and 4 (the four candidates in parallel),
and the best of them is kept if it improves the score; sweeps over all coordinates repeat until one
improves nothing or --sweeps is reached.

Tuned options: the neural-network controllers d and eta (Kp, Kv and hidden stay the paper's); pd kp,
kd; ctc kp, kd; smc lam, kd, k; adaptive kv, f, g.

    python scripts/tune_gains.py cnnsmc --start '{"d": [240, 92, 320], "eta": [3.5e-7, 7e-7, 7e-7]}'
"""

from __future__ import annotations

import argparse
import json
import math
from multiprocessing import Pool

import numpy as np

import nnsmc
from nnsmc import metrics

FACTORS = (0.25, 0.5, 2.0, 4.0)
TUNED = {"cnnsmc": ("d", "eta"), "dnnsmc": ("d", "eta"), "scnnsmc": ("d", "eta"), "sdnnsmc": ("d", "eta"),
         "pd": ("kp", "kd"), "ctc": ("kp", "kd"), "smc": ("lam", "kd", "k"), "adaptive": ("kv", "f", "g")}


def run_score(s: dict) -> float:
    """The score of one run's summary (module docstring)."""
    if s["diverged"]:
        return 1e4
    settle = [s["ptp_settling_time_s"], *s["load_settling_time_s"]]
    return (s["ptp_peak_error_mm"] + max(s["load_peak_error_mm"])
            + 5.0 * sum(10.0 if x is None else x for x in settle) + 20.0 * sum(s["saturation_time_s"]))


def score(name: str, gains: dict, seed: int) -> tuple[float, dict]:
    robot = nnsmc.default_robot()
    scen = nnsmc.scenario("paper")
    ctrl = nnsmc.make_controller(name, robot, seed=seed, **gains)
    res = nnsmc.simulate(robot, ctrl, scen, seed=seed)
    s = metrics.summary(res, robot.torque_limits_Nm)
    return run_score(s), s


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


def _coordinates(gains: dict) -> list[tuple[str, int | None]]:
    return [(key, i) for key, value in gains.items()
            for i in (range(len(value)) if isinstance(value, list) else [None])]


def _scaled(gains: dict, key: str, index: int | None, factor: float) -> dict:
    g = {k: (list(v) if isinstance(v, list) else v) for k, v in gains.items()}
    if index is None:
        g[key] *= factor
    else:
        g[key][index] *= factor
    return g


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("controller", choices=sorted(TUNED))
    parser.add_argument("--start", type=json.loads, default=None, help="JSON object of the start gains")
    parser.add_argument("--sweeps", type=int, default=2)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    defaults = nnsmc.make_controller(args.controller).options
    best = {k: (list(np.atleast_1d(getattr(defaults, k)).astype(float)) if isinstance(getattr(defaults, k), tuple)
                else float(getattr(defaults, k))) for k in TUNED[args.controller]}
    best.update(args.start or {})
    with Pool(args.workers) as pool:
        best_value, _, best_info = evaluate(pool, args.controller, [best], args.seeds)[0]
        print(json.dumps({"start": best, "score": best_value, **best_info}), flush=True)
        for _ in range(args.sweeps):
            improved = False
            for key, index in _coordinates(best):
                candidates = [_scaled(best, key, index, f) for f in FACTORS]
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
