"""Benchmarks, measured in one process and one run (docs/PERFORMANCE.md).

- controller step: median and 99th percentile wall time of `ctrl.step` called from Python as the
  loop calls it, on inputs recorded from a closed-loop run, for every registered controller; for the
  neural-network controllers also the NumPy reference step on the same inputs, and the ratio;
- scenario: median wall time of the whole scenario per controller over several runs on the analytic
  plant and its real-time factor (simulated seconds per wall second), with the integrator settings;
  the same on the MuJoCo plant (its engine, median of as many runs, the ratio), and one run there of
  the Python loop, the reference the MuJoCo engine is measured against;
- memory: bytes of a run's record per simulated second, and the peak memory of a 10-minute run;
- the Gymnasium environment (nnsmc.envs, with the [gym] extra): steps per second under random torques;
- start-up: wall time of `nnsmc reproduce` in a fresh process with empty caches, as on a fresh
  machine (cold: kernel compilation, matplotlib's font cache and Python's bytecode included), and
  again with those caches filled (warm);
- the anchors, if asked for (studies/anchors): nnsmc against Pinocchio's calls, MuJoCo's mj_step loop
  and mujoco.rollout, PyTorch's NNSMC step and Gymnasium's Reacher and Pusher, as ratios.
"""

from __future__ import annotations

import functools
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._jit import kernel
from ..analysis.result import SERIES
from ..controllers import controller_names, make_controller
from ..controllers.compiled import controller_step
from ..interrupts import die_with_parent
from ..model.robot import Robot
from ..model.robots import default_robot
from ..sim.plant import AnalyticPlant
from ..sim.scenarios import scenario
from ..sim.simulation import simulate
from .anchors.timing import wall

ANCHOR_ROUNDS = 3       # the anchors' rounds: fewer than benchmarks/anchors.py's 7, for a short bench


def percentiles_us(samples_ns: np.ndarray) -> dict[str, float]:
    return {"median_us": float(np.median(samples_ns) / 1e3), "p99_us": float(np.percentile(samples_ns, 99) / 1e3)}


def time_steps(step, inputs: tuple[np.ndarray, ...], repeats: int) -> np.ndarray:
    """Wall time (ns) of each of `repeats` calls step(q, qd, q_ref, qd_ref, qdd_ref), cycling inputs."""
    n = len(inputs[0])
    out = np.empty(repeats, dtype=np.int64)
    clock = time.perf_counter_ns
    for i in range(repeats):
        k = i % n
        args = (inputs[0][k], inputs[1][k], inputs[2][k], inputs[3][k], inputs[4][k])
        t0 = clock()
        step(*args)
        out[i] = clock() - t0
    return out


@kernel
def _empty_step(mem, q, qd, q_ref, qd_ref, qdd_ref, tau) -> None:
    """A compiled function with the neural-network step's arguments that does nothing."""


@kernel
def _repeated_step(kind, mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau, n: int) -> None:
    for _ in range(n):
        controller_step(kind, mem, par, nominal, like, q, qd, q_ref, qd_ref, qdd_ref, tau)


def step_anatomy(ctrl, inputs: tuple[np.ndarray, ...], repeats: int) -> dict[str, float]:
    """Where a neural-network step's time goes: the call from Python of an empty compiled function
    with the same arguments (plus the output array), and the step's own compute inside a compiled
    loop (median of 20 blocks of `repeats` // 20 steps)."""
    kind, own_mem, par, nominal = ctrl.compiled()
    mem = own_mem.copy()
    n = ctrl.robot.n_joints

    def floor(q, qd, q_ref, qd_ref, qdd_ref):
        tau = np.empty(n)
        _empty_step(mem, q, qd, q_ref, qd_ref, qdd_ref, tau)
        return tau

    floor(*(x[0] for x in inputs))
    call = percentiles_us(time_steps(floor, inputs, repeats))["median_us"]
    args = (kind, mem, par, nominal, (0.0,) * n, *(x[len(x) // 2].copy() for x in inputs), np.empty(n))
    block = max(1, repeats // 20)
    _repeated_step(*args, 1)
    compute = np.median([wall(lambda: _repeated_step(*args, block)) for _ in range(20)]) / block * 1e6
    return {"call_from_python_us": call, "compute_us": float(compute)}


def record_memory(duration_s: float = 600.0) -> dict[str, float]:
    """Record size per simulated second (from a short run) and the traced peak memory of one run of
    `duration_s` simulated seconds (CNNSMC holding a pose)."""
    robot = default_robot()
    ctrl = make_controller("cnnsmc", robot)
    short = simulate(robot, ctrl, scenario("hold", duration_s=10.0))
    per_s = sum(getattr(short, name).nbytes for name in SERIES) / 10.0
    tracemalloc.start()
    simulate(robot, ctrl, scenario("hold", duration_s=duration_s))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return {"record_bytes_per_simulated_s": per_s, "long_run_s": duration_s, "long_run_peak_MB": peak / 1e6}


def _drive(env, actions) -> int:
    """Step env through `actions`, resetting (seed 1, 2, ...) each episode that ends; the episodes ended."""
    episodes = 0
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            episodes += 1
            env.reset(seed=episodes)
    return episodes


def gym_env_speed(steps: int = 20000, warmup_steps: int = 200) -> dict[str, float]:
    """Steps per wall second of nnsmc.envs (scenario `paper`) under uniformly random torques within
    the motor limits, drawn beforehand (torques in N m and the observation's rows, the layout of the
    measurements in benchmarks/HISTORY.md); an episode that ends is reset (resets are timed too). The
    first `warmup_steps` of them run untimed first (the kernels' compilation or cache load, and an
    episode's end and reset), then the timed steps begin again from reset(seed=0)."""
    from ..envs import ArmPayloadEnv

    env = ArmPayloadEnv(observation="rows", action="torque")
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps)]
    env.reset(seed=0)
    _drive(env, actions[:warmup_steps])
    env.reset(seed=0)
    t0, cpu0 = time.perf_counter(), time.process_time()
    episodes = _drive(env, actions)
    wall_s, cpu_s = time.perf_counter() - t0, time.process_time() - cpu0
    return {"steps": steps, "episodes": episodes, "step_us": wall_s / steps * 1e6, "cpu_step_us": cpu_s / steps * 1e6,
            "real_time_factor": steps * env.scenario.sample_time_s / wall_s}


def startup_times() -> dict[str, float]:
    """Wall and CPU time (user and system, its children included) of `nnsmc reproduce` cold, as on a
    fresh machine (empty kernel cache, matplotlib font cache and bytecode cache), and warm (the same
    caches again), and cold over warm of each (the CPU ratio is the one a loaded machine moves least)."""
    command = [sys.executable, "-m", "nnsmc.cli", "reproduce", "--out"]
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NNSMC_CACHE_DIR=str(Path(tmp) / "cache"), MPLCONFIGDIR=str(Path(tmp) / "matplotlib"),
                   PYTHONPYCACHEPREFIX=str(Path(tmp) / "bytecode"))
        times = {}
        for kind in ("cold", "warm"):
            t0, cpu0 = time.perf_counter(), _children_cpu_s()
            subprocess.run([*command, str(Path(tmp) / kind)], env=env, check=True, capture_output=True,
                           preexec_fn=functools.partial(die_with_parent, os.getpid()))
            times[f"reproduce_{kind}_s"] = time.perf_counter() - t0
            times[f"reproduce_{kind}_cpu_s"] = _children_cpu_s() - cpu0
    for measure in ("s", "cpu_s"):
        times[f"cold_over_warm_{measure}"] = times[f"reproduce_cold_{measure}"] / times[f"reproduce_warm_{measure}"]
    return times


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)     # the finished children, theirs included
    return usage.ru_utime + usage.ru_stime


def _has_gym() -> bool:
    import importlib.util

    return importlib.util.find_spec("gymnasium") is not None


def stages(controllers: list[str] | None = None, *, memory: bool = True, startup: bool = True,
           anchors: Sequence[str] = ()) -> list[str]:
    """The stages run_benchmarks goes through, in order: one per controller, then memory, the
    Gymnasium environment (with the [gym] extra installed), start-up, one per section of the anchors."""
    return [*(controllers or controller_names()), *(["memory"] if memory else []),
            *(["gym environment"] if memory and _has_gym() else []), *(["start-up"] if startup else []),
            *(f"anchors: {section}" for section in anchors)]


def _simulated_s(result, scen) -> float:
    """The simulated time of a run: the scenario's duration, or where an aborted run stopped."""
    return scen.duration_s if result.meta["status"] == "completed" else float(result.t[-1])


def run_benchmarks(*, repeats: int = 20000, scenario_name: str = "paper", controllers: list[str] | None = None,
                   runs: int = 5, mujoco: bool = True, memory: bool = True, startup: bool = True,
                   anchors: Sequence[str] = (), anchor_rounds: int = ANCHOR_ROUNDS, robot: Robot | None = None,
                   progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Every figure `nnsmc bench` measures (docs/PERFORMANCE.md), as plain data; progress(stage) is called as each of
    stages(...) begins. `robot` (default: the default arm) is the arm of the controller stages and of the
    anchors' calls, loop and accuracy (`anchors`: some of anchors.run.SECTIONS, alternated `anchor_rounds`
    times); memory, the Gymnasium environment and start-up are measured on the default arm."""
    robot = robot if robot is not None else default_robot()
    names = controllers or controller_names()
    begin = progress if progress is not None else (lambda stage: None)
    scen = scenario(scenario_name, robot=robot)
    plant = AnalyticPlant(robot)
    report: dict[str, Any] = {
        "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine(),
                    "system": platform.platform(), "cores": os.cpu_count()},
        "robot": {"name": robot.name, "joints": robot.n_joints},
        "scenario": {"name": scen.name, "duration_s": scen.duration_s, "sample_time_s": scen.sample_time_s,
                     "integrator": f"RK4, {plant.substeps} substeps per sample", "runs": runs},
        "controllers": {},
    }
    for name in names:
        begin(name)
        ctrl = make_controller(name, robot)
        result = simulate(robot, ctrl, scen)   # warm-up (compilation or cache load) and the recorded inputs
        walls = [wall(lambda: simulate(robot, ctrl, scen)) for _ in range(runs)]
        inputs = (result.q_meas, result.qd_meas, result.q_ref, result.qd_ref, result.qdd_ref)
        ctrl.reset()
        wall_s = float(np.median(walls))
        simulated_s = _simulated_s(result, scen)
        entry: dict[str, Any] = {
            "step": percentiles_us(time_steps(ctrl.step, inputs, repeats)),
            "engine": result.meta["engine"],
            "status": result.meta["status"],
            "simulated_s": simulated_s,
            "scenario_wall_s": wall_s,
            "real_time_factor": simulated_s / wall_s,
        }
        reference = getattr(ctrl, "reference_step", None)
        if reference is not None:
            ctrl.reset()
            entry["reference_step"] = percentiles_us(time_steps(reference, inputs, max(1000, repeats // 10)))
            entry["reference_to_compiled"] = entry["reference_step"]["median_us"] / entry["step"]["median_us"]
            entry["step_anatomy"] = step_anatomy(ctrl, inputs, repeats)
        if mujoco:
            from ..sim.mujoco_plant import MuJoCoPlant

            mj_plant = MuJoCoPlant(robot.with_payload(scen.initial_payload), sample_time_s=scen.sample_time_s)
            mj_result = simulate(robot, ctrl, scen, plant=mj_plant)   # warm-up
            entry["mujoco_engine"] = mj_result.meta["engine"]
            entry["mujoco_wall_s"] = float(np.median([wall(lambda: simulate(robot, ctrl, scen, plant=mj_plant))
                                                      for _ in range(runs)]))
            entry["mujoco_real_time_factor"] = _simulated_s(mj_result, scen) / entry["mujoco_wall_s"]
            entry["mujoco_to_analytic"] = entry["mujoco_wall_s"] / wall_s
            entry["mujoco_python_wall_s"] = wall(lambda: simulate(robot, ctrl, scen, plant=mj_plant, engine="python"))
            entry["mujoco_engine_speedup"] = entry["mujoco_python_wall_s"] / entry["mujoco_wall_s"]
        report["controllers"][name] = entry
    if memory:
        begin("memory")
        report["memory"] = record_memory()
        if _has_gym():
            begin("gym environment")
            report["gym_env"] = gym_env_speed()
    if startup:
        begin("start-up")
        report["startup"] = startup_times()
    if anchors:
        from .anchors.run import run_anchors

        report["anchors"] = run_anchors([robot], list(anchors), anchor_rounds, progress=begin)
    return report


def format_report(report: dict[str, Any]) -> str:
    """The report as Markdown tables."""
    s = report["scenario"]
    arm = report["robot"]
    lines = [f"arm `{arm['name']}` ({arm['joints']} joints), "
             f"scenario `{s['name']}` ({s['duration_s']} s, {s['integrator']}, median of {s['runs']} runs); "
             f"{report['machine']['processor']}, {report['machine']['cores']} cores, "
             f"Python {report['machine']['python']}", "",
             "| controller | step median [us] | step p99 [us] | NumPy reference median [us] | ratio | "
             "engine | scenario wall [s] | real-time factor | MuJoCo plant wall [s] | MuJoCo / analytic |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name, e in report["controllers"].items():
        ref = e.get("reference_step")
        cells = [name, f"{e['step']['median_us']:.2f}", f"{e['step']['p99_us']:.2f}",
                 f"{ref['median_us']:.1f}" if ref else "-", f"{e['reference_to_compiled']:.0f}x" if ref else "-",
                 e["engine"], f"{e['scenario_wall_s']:.3f}",
                 f"{e['real_time_factor']:.0f}" + ("" if e["status"] == "completed" else
                                                   f" ({e['status']} at {e['simulated_s']:.2f} s)"),
                 f"{e['mujoco_wall_s']:.2f}" if "mujoco_wall_s" in e else "-",
                 f"{e['mujoco_to_analytic']:.0f}x" if "mujoco_wall_s" in e else "-"]
        lines.append("| " + " | ".join(cells) + " |")
    on_mujoco = {n: e for n, e in report["controllers"].items() if "mujoco_wall_s" in e}
    if on_mujoco:
        lines += ["", "| MuJoCo plant | engine | wall [s] | real-time factor | Python loop wall [s] | speed-up |",
                  "|---|---|---|---|---|---|"]
        lines += [f"| {n} | {e['mujoco_engine']} | {e['mujoco_wall_s']:.2f} | {e['mujoco_real_time_factor']:.0f} | "
                  f"{e['mujoco_python_wall_s']:.2f} | {e['mujoco_engine_speedup']:.1f}x |"
                  for n, e in on_mujoco.items()]
    anatomy = {n: e["step_anatomy"] for n, e in report["controllers"].items() if "step_anatomy" in e}
    if anatomy:
        lines += ["", "| step anatomy | call of an empty kernel with the same arguments [us] | "
                      "compute inside a compiled loop [us] |", "|---|---|---|"]
        lines += [f"| {n} | {a['call_from_python_us']:.2f} | {a['compute_us']:.2f} |" for n, a in anatomy.items()]
    if "memory" in report:
        m = report["memory"]
        lines += ["", f"record: {m['record_bytes_per_simulated_s'] / 1e3:.0f} kB per simulated second; "
                      f"a {m['long_run_s']:.0f} s run peaks at {m['long_run_peak_MB']:.0f} MB (traced)"]
    if "gym_env" in report:
        g = report["gym_env"]
        lines += ["", f"Gymnasium environment, random torques: {g['step_us']:.1f} us per step "
                      f"({g['cpu_step_us']:.1f} us of CPU time), {g['real_time_factor']:.0f}x real time "
                      f"({g['steps']} steps, {g['episodes']} episodes)"]
    if "startup" in report:
        st = report["startup"]
        lines += ["", f"`nnsmc reproduce`: cold {st['reproduce_cold_s']:.1f} s (empty caches, as on a fresh machine), "
                      f"warm {st['reproduce_warm_s']:.1f} s: {st['cold_over_warm_s']:.1f}x; CPU time cold "
                      f"{st['reproduce_cold_cpu_s']:.1f} s, warm {st['reproduce_warm_cpu_s']:.1f} s: "
                      f"{st['cold_over_warm_cpu_s']:.1f}x"]
    if "anchors" in report:
        from .anchors.report import comparison, markdown

        a = report["anchors"]
        lines += ["", f"Against the anchors ({a['rounds']} rounds, Pinocchio {a['pinocchio']}, MuJoCo {a['mujoco']}):",
                  "", markdown(a)]
        if "baseline" in a:
            lines += ["", comparison(a["baseline"])]
    return "\n".join(lines) + "\n"
