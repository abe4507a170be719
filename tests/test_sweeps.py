"""Sweeps: the plan, bad input caught before any work, rows written as runs finish, resuming, the
same table whatever the workers, and the real Dask path on a LocalCluster."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pandas as pd
import pytest
from _helpers import Serial
from click.testing import CliRunner

import nnsmc
from nnsmc.cli import main
from nnsmc.errors import ConfigError
from nnsmc.studies.sweeps.executors import WORKER_DIED, DaskCluster, LocalPool
from nnsmc.studies.sweeps.run import run_sweep
from nnsmc.studies.sweeps.runner import run_one
from nnsmc.studies.sweeps.spec import Sweep

pytestmark = pytest.mark.slow  # sweeps on worker pools and Dask clusters

SMOKE = Path(__file__).resolve().parent.parent / "examples" / "sweep-smoke.toml"
SHORT = {"controller": "dnnsmc", "scenario": {"name": "ptp", "duration_s": 1.6, "payload_time_s": 1.2}}


def _short(grid: dict, **extra) -> Sweep:
    return Sweep.from_dict({"base": SHORT, "grid": grid, **extra})


def _same_apart_from_wall_time(a: pd.DataFrame, b: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(a.drop(columns="wall_s"), b.drop(columns="wall_s"))


def test_plan_is_the_grid_product_times_the_random_draws_and_reproducible():
    sweep = _short({"seed": [0, 1], "plant.mass_scale": [0.9, 1.1]},
                   random={"samples": 3, "seed": 5, "axes": {"plant.friction_scale": {"uniform": [0.7, 1.3]},
                                                             "sensor.noise_counts": {"choice": [0.0, 1.0]}}})
    runs = sweep.runs()
    assert len(runs) == 12 and [r.index for r in runs] == list(range(12))
    assert runs[0].values["seed"] == 0 and runs[0].values["plant.mass_scale"] == 0.9
    assert runs[3].values["plant.mass_scale"] == 1.1 and runs[6].values["seed"] == 1
    draws = [r.values["plant.friction_scale"] for r in runs[:3]]
    assert len(set(draws)) == 3 and all(0.7 <= d <= 1.3 for d in draws)
    assert [r.values["plant.friction_scale"] for r in runs[3:6]] == draws   # each draw meets every grid point
    assert [r.values for r in sweep.runs()] == [r.values for r in runs]
    other = _short(sweep.grid, random={"samples": 3, "seed": 6, "axes": sweep.random_axes})
    assert other.fingerprint() != sweep.fingerprint()


@pytest.mark.parametrize("data, match", [
    ({"base": SHORT, "grid": {"plant.mass": [1.0]}, "extra": 1}, r"unknown key\(s\) \['extra'\]"),
    ({"base": SHORT, "grid": {"mass_scale": [1.0]}}, "unknown axis 'mass_scale'"),
    ({"base": SHORT, "grid": {"seed": []}}, "grid axis 'seed' is empty"),
    ({"base": SHORT, "grid": {"seed": 3}}, "must be a list"),
    ({"grid": {"seed": [1]}}, r"needs a \[base\] table"),
    ({"base": SHORT, "random": {"samples": 2, "axes": {"seed": {"normal": [0, 1]}}}}, "must be one of"),
    ({"base": SHORT, "random": {"samples": 2, "axes": {"plant.mass_scale": {"uniform": [2, 1]}}}}, "lo <= hi"),
    ({"base": SHORT, "random": {"samples": 0, "axes": {"seed": {"integers": [0, 9]}}}}, "samples is 0"),
])
def test_bad_sweep_files_are_named(data, match):
    with pytest.raises(ConfigError, match=match):
        Sweep.from_dict(data)


@pytest.mark.parametrize("grid, match", [
    ({"plant.mass_scale": [1.0, -0.5]}, r"run 1 .*mass_scale"),
    ({"controller_options.etta": [1e-6]}, r"unknown option\(s\) \['etta'\]"),
    ({"gain_scale.hidden": [2.0]}, "no real-valued option 'hidden'"),
    ({"controller": ["dnnsmc", "nope"]}, "nope"),
])
def test_every_run_is_validated_before_any_work(tmp_path, grid, match):
    sweep = _short(grid)
    with pytest.raises(ConfigError, match=match):
        run_sweep(sweep, tmp_path / "out", Serial())
    assert not (tmp_path / "out").exists()


def test_gain_scale_multiplies_the_controllers_own_gain():
    sweep = _short({"gain_scale.eta": [0.5, 2.0]})
    rows = [run_one(sweep.base, run) for run in sweep.runs()]
    assert all(r["error"] == "" for r in rows)
    assert rows[0]["steady_state_error_mm"] != rows[1]["steady_state_error_mm"]


def test_a_run_that_fails_is_a_row_with_its_error_and_the_sweep_goes_on(tmp_path):
    sweep = _short({"sensor.noise_counts": [0.0, 1e5]})   # 1e5 counts: about one radian of noise
    outcome = run_sweep(sweep, tmp_path, Serial())
    table = outcome.table.set_index("sensor.noise_counts")
    assert table.loc[0.0, "error"] == "" and table.loc[0.0, "diverged"] == False  # noqa: E712
    assert "stopped at t =" in table.loc[1e5, "error"] and table.loc[1e5, "diverged"] == True  # noqa: E712
    assert outcome.failed == 1 and (tmp_path / "report.md").exists() and (tmp_path / "distributions.png").exists()


def test_local_pool_and_serial_give_the_same_table_and_a_rerun_completes_only_what_is_missing(tmp_path):
    sweep = _short({"controller": ["dnnsmc", "sdnnsmc"], "seed": [0, 1, 2]})
    serial = run_sweep(sweep, tmp_path / "serial", Serial()).table
    pool = LocalPool(2)
    try:
        pooled = run_sweep(sweep, tmp_path / "pool", pool)
        assert run_sweep(sweep, tmp_path / "pool", pool).ran == 0   # the same pool serves again
    finally:
        pool.close()
    assert pooled.ran == 6 and len(pooled.table) == 6 and list(pooled.table["run"]) == list(range(6))
    _same_apart_from_wall_time(serial, pooled.table)
    for column in ("controller", "seed", "ptp_peak_error_mm", "steady_state_error_mm", "load_peak_error_mm_1",
                   "max_abs_torque_Nm_3", "wall_s", "error"):
        assert column in pooled.table
    assert pd.read_parquet(tmp_path / "pool" / "sweep.parquet").shape == pd.read_csv(
        tmp_path / "pool" / "sweep.csv").shape == pooled.table.shape

    # an interrupted sweep: two rows lost and the last line cut in half by a crash
    rows = (tmp_path / "pool" / "rows.jsonl").read_text().splitlines()
    (tmp_path / "pool" / "rows.jsonl").write_text("\n".join(rows[:3]) + "\n" + rows[3][:20])
    again = run_sweep(sweep, tmp_path / "pool", Serial())
    assert again.ran == 3
    _same_apart_from_wall_time(serial, again.table)
    assert run_sweep(sweep, tmp_path / "pool", Serial()).ran == 0


def test_an_output_folder_belongs_to_one_plan(tmp_path):
    run_sweep(_short({"seed": [0]}), tmp_path, Serial())
    with pytest.raises(ConfigError, match="another sweep plan"):
        run_sweep(_short({"seed": [1]}), tmp_path, Serial())


def _crash_on_run_1(base, run):
    if run.index == 1:
        os._exit(3)
    return run_one(base, run)


def _die_once(base, run):
    """Kills its worker the first time run 0 starts (as an outside kill would), then runs normally."""
    flag = Path(base["_flag_dir"]) / "died"
    if run.index == 0 and not flag.exists():
        flag.write_text("x")
        os._exit(9)
    return run_one({k: v for k, v in base.items() if k != "_flag_dir"}, run)


def test_a_run_that_kills_its_worker_is_a_failed_row_and_the_others_finish():
    sweep = _short({"seed": [0, 1, 2, 3]})
    pool = LocalPool(2)
    try:
        rows = {row["run"]: row for row in pool.results(_crash_on_run_1, sweep.base, sweep.runs())}
    finally:
        pool.close()
    assert sorted(rows) == [0, 1, 2, 3]
    assert rows[1]["error"] == WORKER_DIED and rows[1]["seed"] == 1
    assert all(rows[i]["error"] == "" and rows[i]["steady_state_error_mm"] > 0 for i in (0, 2, 3))


def test_a_worker_killed_from_outside_loses_no_run(tmp_path):
    sweep = _short({"seed": [0, 1, 2]})
    pool = LocalPool(2)
    try:
        rows = list(pool.results(_die_once, {**sweep.base, "_flag_dir": str(tmp_path)}, sweep.runs()))
    finally:
        pool.close()
    assert sorted(r["run"] for r in rows) == [0, 1, 2] and all(r["error"] == "" for r in rows)


def test_dask_local_cluster_gives_the_same_table(tmp_path):
    from distributed import Client, LocalCluster

    sweep = _short({"controller": ["dnnsmc", "sdnnsmc"], "seed": [0, 1]})
    serial = run_sweep(sweep, tmp_path / "serial", Serial()).table
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        executor = DaskCluster(cluster.scheduler_address)
        try:
            outcome = run_sweep(sweep, tmp_path / "dask", executor)
        finally:
            executor.close()
        with Client(cluster) as client:                   # nnsmc.sweep on the caller's own client
            from_python = nnsmc.sweep({"base": SHORT, "grid": sweep.grid}, client, out=tmp_path / "client")
            assert client.status == "running"             # left open for its owner
    assert outcome.ran == 4 and from_python.ran == 4
    _same_apart_from_wall_time(serial, outcome.table)
    _same_apart_from_wall_time(serial, from_python.table)
    assert (tmp_path / "client" / "report.md").is_file()


def test_a_sweep_without_its_extra_says_which_extra_to_install(tmp_path, monkeypatch):
    import nnsmc._extras

    real = nnsmc._extras.find_spec
    monkeypatch.setattr(nnsmc._extras, "find_spec", lambda name: None if name == "pyarrow" else real(name))
    result = CliRunner().invoke(main, ["sweep", str(SMOKE), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert result.output.startswith("error: nnsmc sweep needs pyarrow, from the [sweeps] extra")
    assert not (tmp_path / "o").exists()


def test_dask_records_a_run_that_kills_its_worker_and_goes_on(tmp_path):
    import dask
    from distributed import LocalCluster

    sweep = _short({"seed": [0, 1, 2]})
    # no retry, and one task per worker thread at a time: only the run on the dying worker is lost
    with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                          "distributed.scheduler.worker-saturation": 1.0}), \
            LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        executor = DaskCluster(cluster.scheduler_address)
        try:
            rows = {row["run"]: row for row in executor.results(_crash_on_run_1, sweep.base, sweep.runs())}
        finally:
            executor.close()
    assert sorted(rows) == [0, 1, 2] and rows[1]["error"].startswith("KilledWorker")
    assert rows[0]["error"] == rows[2]["error"] == ""


def test_cli_smoke_sweep_and_its_errors(tmp_path):
    runner = CliRunner()
    out = tmp_path / "smoke"
    result = runner.invoke(main, ["sweep", str(SMOKE), "--out", str(out), "--workers", "2"])
    assert result.exit_code == 0, result.output
    table = pd.read_parquet(out / "sweep.parquet")
    assert len(table) == 8 and set(table["controller"]) == {"cnnsmc", "dnnsmc"} and set(table["seed"]) == {0, 1, 2, 3}
    assert "8 of 8 runs finished (8 now" in result.output and "| dnnsmc | 4 |" in result.output
    assert json.loads((out / "plan.json").read_text())["runs"] == 8

    too_many = runner.invoke(main, ["sweep", str(SMOKE), "--out", str(tmp_path / "x"), "--max-runs", "5"])
    assert too_many.exit_code == 2 and "more than the maximum 5; pass --yes" in too_many.output
    assert not (tmp_path / "x").exists()
    no_scheduler = runner.invoke(main, ["sweep", str(SMOKE), "--out", str(tmp_path / "y"),
                                        "--scheduler", "tcp://127.0.0.1:9"])
    assert no_scheduler.exit_code == 2 and "cannot reach the Dask scheduler" in no_scheduler.output
    assert not (tmp_path / "y").exists()
    bad = tmp_path / "bad.toml"
    shutil.copy(SMOKE, bad)
    bad.write_text(bad.read_text().replace("seed = [0, 1, 2, 3]", "seed = []"))
    empty = runner.invoke(main, ["sweep", str(bad)])
    assert empty.exit_code == 2 and "grid axis 'seed' is empty" in empty.output
    missing = runner.invoke(main, ["sweep", str(tmp_path / "none.toml")])
    assert missing.exit_code == 2 and "no sweep file at" in missing.output


def test_an_axis_of_mixed_types_is_written_as_text(tmp_path):
    from nnsmc.studies.sweeps.store import SweepStore

    sweep = _short({"seed": [0, 1]})
    store = SweepStore(tmp_path, sweep)
    store.append({"run": 0, "controller_options.accel_cutoff_hz": 40.0, "diverged": False, "error": ""})
    store.append({"run": 1, "controller_options.accel_cutoff_hz": "off", "error": "ConfigError: ..."})
    frame = store.write_tables()
    assert list(pd.read_parquet(tmp_path / "sweep.parquet")["controller_options.accel_cutoff_hz"]) == ["40.0", "off"]
    assert list(frame["error"]) == ["", "ConfigError: ..."]
