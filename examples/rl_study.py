"""A learned policy beside the adaptive controllers (docs/GYM.md, "A learned policy"): SAC of
Stable-Baselines3 (the [rl] extra) trained on nnsmc/ArmPayload-v0 through a shortened `paper`
scenario (the PTP move, the payload put on, taken off), then measured with the metrics of
`nnsmc compare` (nnsmc.analysis.metrics.summary) beside CNNSMC, DNNSMC and PD on held-out seeds,
on the nominal arm and on one whose link masses are scaled (a plant the policy never trained on).

    python examples/rl_study.py train --out results/rl-study --steps 60000   # again: continues
    python examples/rl_study.py evaluate --out results/rl-study              # table.md, curve.png

`train` is resumable: every --checkpoint-every steps it saves the policy, its replay buffer and the
wall time so far into --out (each file replaced atomically), and evaluates the policy on the
validation seed (one row of curve.csv); run again with the same or a larger --steps, it continues
from the last checkpoint. A seed drives the sensor's noise (SENSOR: 2 counts) and, for the
controllers, their initial weights; training episodes draw theirs from the environment's generator.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import nnsmc
from nnsmc.analysis.metrics import summary
from nnsmc.sampling import DEFAULT_SAMPLE_TIME_S
from nnsmc.sim.mismatch import true_robot

SENSOR = nnsmc.SensorConfig(noise_counts=2.0)
SCENARIO = {"first_change_s": 3.0, "change_interval_s": 2.0, "n_changes": 2, "duration_s": 7.0}
ENV_OPTIONS = {"scenario": "paper", "tip_error_observed": True, "stop_penalty": 1e5, "torque_penalty": 1.0}
REWARD_SCALE = 0.01             # the learner's reward: this times the environment's (mm per step)
VALIDATION_SEED = 7
HELD_OUT_SEEDS = (101, 102, 103, 104, 105)
MASS_SCALE = 1.3                # the mismatched arm: every link 30 % heavier than the nominal model
CONTROLLERS = ("cnnsmc", "dnnsmc", "pd")


def make_env(scenario_options: dict, mismatch: dict | None = None, *, learner: bool = False) -> gym.Env:
    """The environment of the study, as gym.make gives it; for the learner, its reward scaled."""
    env = gym.make("nnsmc/ArmPayload-v0", scenario_options=scenario_options, mismatch=mismatch, sensor=SENSOR,
                   **ENV_OPTIONS)
    return gym.wrappers.TransformReward(env, lambda r: REWARD_SCALE * r) if learner else env


def policy_episode(model, env: gym.Env, seed: int) -> nnsmc.Result:
    """One deterministic episode of the policy; the episode's Result (as simulate records it)."""
    obs, _ = env.reset(seed=seed)
    while True:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            return env.unwrapped.result()


def _save(model, out: Path, state: dict) -> None:
    """The checkpoint: policy, replay buffer, state.json, each replaced atomically."""
    model.save(out / "model.tmp.zip")
    os.replace(out / "model.tmp.zip", out / "model.zip")
    model.save_replay_buffer(out / "replay.tmp.pkl")
    os.replace(out / "replay.tmp.pkl", out / "replay.pkl")
    (out / "state.tmp.json").write_text(json.dumps(state, indent=1))
    os.replace(out / "state.tmp.json", out / "state.json")


def train(out: Path, steps: int, checkpoint_every: int, scenario_options: dict, seed: int = 0) -> dict:
    """Train SAC to `steps` environment steps in all, from the checkpoint in `out` if there is one."""
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor

    torch.set_num_threads(1)        # the networks are small: a second thread costs more than it gives on 2 cores
    out.mkdir(parents=True, exist_ok=True)
    env = Monitor(make_env(scenario_options, learner=True), str(out / "monitor.csv"), override_existing=False)
    validation = make_env(scenario_options)
    state_file = out / "state.json"
    state = json.loads(state_file.read_text()) if state_file.exists() else {"steps": 0, "wall_s": 0.0}
    if (out / "model.zip").exists():
        model = SAC.load(out / "model.zip", env=env)
        model.load_replay_buffer(out / "replay.pkl")
        print(f"resuming at {model.num_timesteps} steps ({state['wall_s']:.0f} s so far)", flush=True)
    else:
        model = SAC("MlpPolicy", env, buffer_size=max(steps, 1000), learning_starts=min(1000, steps // 2),
                    batch_size=256, gamma=0.99, train_freq=2, gradient_steps=1,
                    policy_kwargs={"net_arch": [128, 128]}, seed=seed, verbose=0)
    started = time.perf_counter()
    wall_before = state["wall_s"]

    class Checkpoints(BaseCallback):
        def _on_step(self) -> bool:
            n = self.model.num_timesteps
            if n % checkpoint_every == 0 or n == steps:
                wall = wall_before + time.perf_counter() - started
                result = policy_episode(self.model, validation, VALIDATION_SEED)
                metrics = summary(result, validation.unwrapped.plant_robot.torque_limits_Nm)
                row = {"steps": n, "wall_s": round(wall, 1), "outcome": metrics["outcome"],
                       "rms_error_mm": metrics["rms_error_mm"], "ptp_peak_error_mm": metrics["ptp_peak_error_mm"],
                       "episode_s": float(result.t[-1])}
                with open(out / "curve.csv", "a", newline="") as f:
                    writer = csv.DictWriter(f, fieldnames=list(row))
                    if f.tell() == 0:
                        writer.writeheader()
                    writer.writerow(row)
                _save(self.model, out, {"steps": n, "wall_s": wall})
                print(f"{n} steps, {wall:.0f} s: validation {metrics['outcome']}, "
                      f"reached t = {row['episode_s']:.2f} s, rms {row['rms_error_mm']:.1f} mm", flush=True)
            return True

    remaining = steps - model.num_timesteps
    if remaining > 0:
        model.learn(remaining, callback=Checkpoints(), reset_num_timesteps=False)
    return json.loads(state_file.read_text())


def _row(metrics: dict) -> dict:
    """The columns of the table, from one run's summary (errors in mm, torque in N m)."""
    loads = [x for x in metrics["load_peak_error_mm"] if x is not None]
    return {"completed": metrics["outcome"] != "diverged", "ptp_peak_mm": metrics["ptp_peak_error_mm"],
            "load_peak_mm": max(loads) if loads else math.nan,
            "steady_mm": metrics["steady_state_error_mm"] if metrics["steady_state_error_mm"] is not None
            else math.nan, "rms_mm": metrics["rms_error_mm"], "torque_rms_Nm": float(np.mean(metrics["torque_rms_Nm"]))}


def evaluate(out: Path, scenario_options: dict, seeds=HELD_OUT_SEEDS, controllers=CONTROLLERS) -> list[dict]:
    """The policy of `out` and the controllers on `seeds`, nominal and mass-mismatched arm: table.json,
    table.md and curve.png into `out`."""
    from stable_baselines3 import SAC

    model = SAC.load(out / "model.zip")
    state = json.loads((out / "state.json").read_text())
    rows = []
    for arm, mismatch in (("nominal", {}), (f"masses x{MASS_SCALE}", {"mass_scale": MASS_SCALE})):
        env = make_env(scenario_options, mismatch)
        plant_robot = true_robot(env.unwrapped.robot, mismatch)
        for name in ("sac", *controllers):
            runs, wall = [], 0.0
            for seed in seeds:
                t0 = time.perf_counter()
                if name == "sac":
                    result = policy_episode(model, env, seed)
                else:
                    controller = nnsmc.make_controller(name, env.unwrapped.robot, seed=seed)
                    result = nnsmc.simulate(plant_robot, controller, env.unwrapped.scenario, sensor=SENSOR, seed=seed)
                wall += time.perf_counter() - t0
                runs.append(_row(summary(result, plant_robot.torque_limits_Nm)))
            row = {"controller": name, "arm": arm, "runs": len(runs), "completed": sum(r["completed"] for r in runs)}
            for key in ("ptp_peak_mm", "load_peak_mm", "steady_mm", "rms_mm", "torque_rms_Nm"):
                row[key] = float(np.nanmedian([r[key] for r in runs])) if any(
                    r[key] is not None and not math.isnan(r[key]) for r in runs) else math.nan
            row["run_wall_s"] = wall / len(runs)
            row["training_steps"] = state["steps"] if name == "sac" else 0
            row["training_wall_s"] = state["wall_s"] if name == "sac" else 0.0
            rows.append(row)
            print(row, flush=True)
    (out / "table.json").write_text(json.dumps(rows, indent=1))
    (out / "table.md").write_text(_markdown(rows, seeds))
    _curve(out)
    return rows


def _markdown(rows: list[dict], seeds) -> str:
    head = ("| controller | arm | completed | PTP peak mm | load-change peak mm | steady state mm | RMS mm | "
            "torque RMS N m | s a run | training steps | training wall s |\n" + "|---" * 11 + "|\n")
    body = "".join(f"| {r['controller']} | {r['arm']} | {r['completed']}/{r['runs']} | {r['ptp_peak_mm']:.3g} | "
                   f"{r['load_peak_mm']:.3g} | {r['steady_mm']:.3g} | {r['rms_mm']:.3g} | {r['torque_rms_Nm']:.3g} | "
                   f"{r['run_wall_s']:.2f} | {r['training_steps']} | {r['training_wall_s']:.0f} |\n" for r in rows)
    return head + body + f"\nMedians over the held-out seeds {list(seeds)}.\n"


def _curve(out: Path) -> None:
    """curve.png: the validation episode's length and RMS tip error, and the training episodes' lengths,
    against the environment steps trained."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(out / "curve.csv") as f:
        curve = list(csv.DictReader(f))
    steps = [int(r["steps"]) for r in curve]
    fig, (reach, error, lengths) = plt.subplots(3, 1, figsize=(6, 5.5), sharex=True)
    reach.plot(steps, [float(r["episode_s"]) for r in curve], "o-", ms=3)
    reach.axhline(SCENARIO["duration_s"], color="grey", lw=0.8, ls="--")
    reach.set_ylabel("validation\nepisode (s)")
    error.semilogy(steps, [float(r["rms_error_mm"]) for r in curve], "o-", ms=3)
    error.set_ylabel("validation RMS\ntip error (mm)")
    monitor = np.genfromtxt(out / "monitor.csv", delimiter=",", skip_header=2, ndmin=2)
    if monitor.size:
        lengths.plot(np.cumsum(monitor[:, 1]), monitor[:, 1] * DEFAULT_SAMPLE_TIME_S, ".", ms=2)
    lengths.set_ylabel("training\nepisode (s)")
    lengths.set_xlabel("environment steps")
    fig.tight_layout()
    fig.savefig(out / "curve.png", dpi=80)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("command", choices=("train", "evaluate"))
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--steps", type=int, default=100000)
    parser.add_argument("--checkpoint-every", type=int, default=5000)
    args = parser.parse_args(argv)
    if args.steps < 2 or args.checkpoint_every < 1:
        parser.error("--steps must be >= 2 and --checkpoint-every >= 1")
    try:
        if args.command == "train":
            train(args.out, args.steps, args.checkpoint_every, SCENARIO)
        else:
            evaluate(args.out, SCENARIO)
    except (nnsmc.NnsmcError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
