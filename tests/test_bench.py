"""The benchmark runs and reports every controller (figures themselves are not asserted: speed is
measured by the benchmark, not by tests)."""

from __future__ import annotations

from nnsmc.bench import format_report, run_benchmarks


def test_bench_reports_step_times_and_real_time_factor():
    report = run_benchmarks(repeats=200, scenario_name="hold", controllers=["pd", "dnnsmc"])
    assert set(report["controllers"]) == {"pd", "dnnsmc"}
    for entry in report["controllers"].values():
        assert entry["step"]["median_us"] > 0 and entry["step"]["p99_us"] >= entry["step"]["median_us"]
        assert entry["real_time_factor"] > 0
    assert "reference_step" in report["controllers"]["dnnsmc"]
    assert "reference_step" not in report["controllers"]["pd"]
    assert "| dnnsmc |" in format_report(report)
