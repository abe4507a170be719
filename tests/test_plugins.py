"""Plug-ins: the example package in examples/, installed here, adds a controller and a scenario that
work from the command line, experiment and sweep files, sweeps and tuning (entry points, docs/PLUGINS.md)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "nnsmc-plugin-example"


@pytest.fixture(scope="module")
def with_plugin(tmp_path_factory):
    """Runs `python -m nnsmc ARGS` (or `python -c CODE`) with the example plug-in installed."""
    target = tmp_path_factory.mktemp("site")
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(EXAMPLE)],
                   check=True, capture_output=True)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(target), os.environ.get("PYTHONPATH", "")]))

    def run(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, *args], env=env, cwd=cwd, capture_output=True, text=True)
    return run


def test_the_plugin_registers_its_controller_and_scenario(with_plugin, tmp_path):
    done = with_plugin(["-c", "import nnsmc; print(nnsmc.controller_names()); print(nnsmc.scenario_names())"],
                       tmp_path)
    assert done.returncode == 0, done.stderr
    controllers, scenarios = done.stdout.splitlines()
    assert "'pid'" in controllers and "'cnnsmc'" in controllers and "'there_and_back'" in scenarios


def test_without_the_plugin_its_names_are_unknown():
    import nnsmc

    assert "pid" not in nnsmc.controller_names() and "there_and_back" not in nnsmc.scenario_names()


def test_a_plugin_controller_runs_from_an_experiment_file_and_the_command_line(with_plugin, tmp_path):
    config = tmp_path / "pid.toml"
    config.write_text('controller = "pid"\n[controller_options]\nki = [1000.0, 1000.0, 300.0]\n'
                      '[scenario]\nname = "there_and_back"\n')
    done = with_plugin(["-m", "nnsmc", "run", str(config), "--out", "run"], tmp_path)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["scenario"] == "there_and_back" and not summary["controllers"]["pid"]["diverged"]
    assert summary["controllers"]["pid"]["config"]["controller"]["options"]["ki"] == [1000.0, 1000.0, 300.0]
    done = with_plugin(["-m", "nnsmc", "reproduce", "--controllers", "pid", "--duration", "21", "--out", "reproduce"],
                       tmp_path)
    assert done.returncode == 0, done.stderr


def test_a_plugin_controller_and_scenario_in_a_sweep_and_a_tuning(with_plugin, tmp_path):
    (tmp_path / "sweep.toml").write_text('[base]\ncontroller = "pid"\n[base.scenario]\nname = "there_and_back"\n'
                                         '[grid]\ncontroller = ["pd", "pid"]\n"gain_scale.kp" = [0.5, 1.0]\n')
    done = with_plugin(["-m", "nnsmc", "sweep", "sweep.toml", "--out", "sweep", "--workers", "1"], tmp_path)
    assert done.returncode == 0, done.stderr
    rows = [json.loads(line) for line in (tmp_path / "sweep" / "rows.jsonl").read_text().splitlines()]
    assert sorted(r["controller"] for r in rows) == ["pd", "pd", "pid", "pid"] and all(r["error"] == "" for r in rows)
    done = with_plugin(["-m", "nnsmc", "tune", "--controllers", "pid", "--out", "tune", "--workers", "1", "--seeds",
                        "0", "--samples", "0", "--starts", "1", "--budget", "1", "--check", "0"], tmp_path)
    assert done.returncode == 0, done.stderr
    assert "pid:" in done.stdout and (tmp_path / "tune" / "pid.jsonl").is_file()


def test_a_plugin_that_fails_to_load_is_skipped_with_a_warning_and_the_others_load(monkeypatch):
    from nnsmc import _plugins

    class Broken:
        name, value = "broken", "nowhere:Thing"

        def load(self):
            raise ImportError("No module named 'nowhere'")

    class Good:
        name, value = "good", "somewhere:thing"

        def load(self):
            return "the thing"

    monkeypatch.setattr(_plugins, "entry_points", lambda group: [Broken(), Good()])
    monkeypatch.setattr(_plugins, "_loaded", set())
    registered: dict[str, object] = {}
    with pytest.warns(UserWarning, match=r"plug-in 'broken' \(nowhere:Thing.*not loaded: ImportError"):
        _plugins.load("nnsmc.test", registered.__setitem__)
    assert registered == {"good": "the thing"}
    _plugins.load("nnsmc.test", registered.__setitem__)          # once per process
    assert registered == {"good": "the thing"}
