"""The benchmark runs and reports every controller (figures themselves are not asserted: speed is
measured by the benchmark, not by tests)."""

from __future__ import annotations

import pytest

from nnsmc.studies.bench import format_report, run_benchmarks, stages

pytestmark = pytest.mark.slow  # the benchmark command, timed runs


def test_bench_reports_step_times_and_real_time_factor():
    begun = []
    report = run_benchmarks(repeats=200, scenario_name="hold", controllers=["pd", "dnnsmc"], runs=2,
                            memory=False, startup=False, progress=begun.append)
    assert begun == stages(["pd", "dnnsmc"], memory=False, startup=False) == ["pd", "dnnsmc"]
    assert set(report["controllers"]) == {"pd", "dnnsmc"}
    for entry in report["controllers"].values():
        assert entry["step"]["median_us"] > 0 and entry["step"]["p99_us"] >= entry["step"]["median_us"]
        assert entry["real_time_factor"] > 0 and entry["engine"] == "compiled"
        assert entry["mujoco_wall_s"] > 0 and entry["mujoco_to_analytic"] == entry["mujoco_wall_s"] / entry[
            "scenario_wall_s"]
        assert entry["mujoco_engine"] == "mujoco" and entry["mujoco_engine_speedup"] > 0
    assert "reference_step" in report["controllers"]["dnnsmc"]
    assert "reference_step" not in report["controllers"]["pd"]
    assert "| dnnsmc |" in format_report(report) and "| MuJoCo plant | engine |" in format_report(report)


def test_record_memory_grows_linearly_with_duration():
    from nnsmc.studies.bench import record_memory

    m = record_memory(duration_s=20.0)
    # 36 float64 values per 2 ms sample (docs/RESULTS-FORMAT.md): 144 kB per simulated second
    assert m["record_bytes_per_simulated_s"] == 36 * 8 * 500 + 36 * 8 / 10.0
    assert 20.0 * m["record_bytes_per_simulated_s"] / 1e6 < m["long_run_peak_MB"] < 200.0


def test_bench_rejects_an_unknown_controller():
    from click.testing import CliRunner

    from nnsmc.cli import main

    out = CliRunner().invoke(main, ["bench", "--controllers", "pd,nope", "--no-startup"])
    assert out.exit_code == 2 and "unknown controller(s) ['nope']" in out.output


def test_bench_runs_the_controller_stages_on_the_arm_it_is_given():
    import nnsmc

    report = run_benchmarks(repeats=200, scenario_name="hold", controllers=["pd"], runs=1, mujoco=False,
                            memory=False, startup=False, robot=nnsmc.builtin_robot("pelican"))
    assert report["robot"] == {"name": "pelican", "joints": 2}
    entry = report["controllers"]["pd"]
    assert entry["status"] == "completed" and entry["simulated_s"] == report["scenario"]["duration_s"]
    assert format_report(report).startswith("arm `pelican` (2 joints), scenario `hold`")


def test_the_gym_speed_times_only_steps_after_an_untimed_warm_up(monkeypatch):
    """The first step compiles or loads the environment's kernels: it must not be in the timed figure."""
    import time
    import types

    import pytest

    pytest.importorskip("gymnasium")
    from nnsmc import envs
    from nnsmc.studies import bench

    events = []
    step = envs.ArmPayloadEnv.step

    def logged_step(self, action):
        events.append("step")
        return step(self, action)

    def clock(read):
        return lambda: events.append("clock") or read()

    monkeypatch.setattr(envs.ArmPayloadEnv, "step", logged_step)
    monkeypatch.setattr(bench, "time", types.SimpleNamespace(perf_counter=clock(time.perf_counter),
                                                             process_time=clock(time.process_time)))
    figures = bench.gym_env_speed(steps=30, warmup_steps=5)
    assert events == ["step"] * 5 + ["clock"] * 2 + ["step"] * 30 + ["clock"] * 2
    assert figures["steps"] == 30 and figures["step_us"] > 0
