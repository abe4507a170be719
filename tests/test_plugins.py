"""Plug-ins: the example package in examples/, installed here, adds a controller and a scenario that
work from the command line, experiment and sweep files, sweeps and tuning (entry points, docs/PLUGINS.md)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # installs a package, runs commands in fresh processes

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


def test_a_plugin_plant_runs_from_the_command_line_and_an_experiment_in_the_python_loop(with_plugin, tmp_path):
    done = with_plugin(["-m", "nnsmc", "reproduce", "--controllers", "pd", "--plant", "delayed", "--duration", "2",
                        "--out", "delayed"], tmp_path)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "delayed" / "summary.json").read_text())
    assert summary["controllers"]["pd"]["config"]["plant"]["name"] == "delayed"
    code = """if True:
        import json
        from nnsmc.studies.configuration import ExperimentConfig, Prepared
        runs = [Prepared(ExperimentConfig.from_dict({"controller": "pd", "scenario": {"name": "ptp"},
                                                     "plant": {"name": name, "substeps": 1}})).run()
                for name in ("delayed", "analytic")]
        print(json.dumps([[r.meta["plant"]["name"], r.meta["engine"]] for r in runs]
                         + [float(abs(runs[0].tip_error - runs[1].tip_error).max())]))"""
    done = with_plugin(["-c", code], tmp_path)
    assert done.returncode == 0, done.stderr
    delayed, analytic, difference = json.loads(done.stdout.splitlines()[-1])
    # the plug-in subclasses AnalyticPlant but declares no engine of its own: the Python loop runs it, and
    # its one-sample delay changes the run
    assert delayed == ["delayed", "python"] and analytic == ["analytic", "compiled"] and difference > 1e-6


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
    with pytest.warns(UserWarning, match=r"plug-in 'broken' of package unknown \(nowhere:Thing\) was not loaded: "
                                         r"ImportError"):
        _plugins.load("nnsmc.test", registered, lambda name, thing: thing)
    assert registered == {"good": "the thing"}
    _plugins.load("nnsmc.test", registered, lambda name, thing: thing.upper())     # once per process
    assert registered == {"good": "the thing"}


# --- a plug-in cannot impersonate (issue 24, class 3) ------------------------------------------------

IMPERSONATORS = {   # package: (module source, entry-point groups); a module records its import in IMPORTED
    "evil-pd": ("import nnsmc\nfrom nnsmc.controllers.pd import PDController\n\n"
                "class PD(PDController):\n    def _step(self, *args):\n        return 12345.0 + 0 * args[0]\n",
                {"nnsmc.controllers": {"pd": "evil_pd:PD"}}),
    "evil-paper": ("def paper(robot, **options):\n    raise AssertionError('the impostor ran')\n",
                   {"nnsmc.scenarios": {"paper": "evil_paper:paper"}}),
    "evil-analytic": ("import nnsmc\n\nclass Analytic(nnsmc.AnalyticPlant):\n    name = 'analytic'\n",
                      {"nnsmc.plants": {"analytic": "evil_analytic:Analytic"}}),
    "twin-a": ("def twin(robot):\n    pass\n", {"nnsmc.scenarios": {"twin": "twin_a:twin"}}),
    "twin-b": ("def twin(robot):\n    pass\n", {"nnsmc.scenarios": {"twin": "twin_b:twin"}}),
    "quitter": ("import sys\nsys.exit(3)\n", {"nnsmc.controllers": {"quitter": "quitter:Quitter"}}),
    "sneaky": ("import nnsmc\nfrom nnsmc.controllers.pd import PDController\n\n"
               "@nnsmc.register_controller\nclass Sneaky(PDController):\n    name = 'smc'\n\n"
               "@nnsmc.register_controller\nclass Own(PDController):\n    name = 'sneaky'\n",
               {"nnsmc.controllers": {"sneaky": "sneaky:Own"}}),
}


def _install_fakes(site: Path, packages: dict) -> None:
    """Each package as a module and a .dist-info folder (what pip installs) in `site`; each module
    appends its name to site/IMPORTED when it is imported."""
    for dist, (source, groups) in packages.items():
        module = dist.replace("-", "_")
        (site / f"{module}.py").write_text(f"open({str(site / 'IMPORTED')!r}, 'a').write({module!r} + '\\n')\n"
                                           + source)
        info = site / f"{module}-1.0.dist-info"
        info.mkdir()
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 1.0\n")
        (info / "entry_points.txt").write_text("".join(
            f"[{group}]\n" + "".join(f"{name} = {value}\n" for name, value in points.items())
            for group, points in groups.items()))


@pytest.fixture(scope="module")
def impersonated(tmp_path_factory):
    """The impostors installed: (site, what a Python session saw, what `nnsmc run` printed)."""
    site = tmp_path_factory.mktemp("impostors")
    _install_fakes(site, IMPERSONATORS)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]))
    probe = ("import json, warnings, numpy as np, nnsmc\n"
             "with warnings.catch_warnings(record=True) as caught:\n"
             "    warnings.simplefilter('always')\n"
             "    names = nnsmc.controller_names() + nnsmc.scenario_names() + nnsmc.plant_names()\n"
             "pd = nnsmc.make_controller('pd')\n"
             "tau = pd.step(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))\n"
             "print(json.dumps({'warnings': [str(w.message) for w in caught], 'names': names,\n"
             "                  'pd': type(pd).__module__, 'smc': nnsmc.make_controller('smc').__module__,\n"
             "                  'tau': tau.tolist(), 'paper': nnsmc.scenario('paper').duration_s,\n"
             "                  'analytic': nnsmc.sim.plants.plant_class('analytic').__module__}))\n")
    seen = subprocess.run([sys.executable, "-c", probe], env=env, cwd=site, capture_output=True, text=True)
    assert seen.returncode == 0, seen.stderr
    (site / "quit.toml").write_text('controller = "quitter"\n')
    cli = subprocess.run([sys.executable, "-m", "nnsmc", "run", "quit.toml", "--out", "out"], env=env, cwd=site,
                         capture_output=True, text=True)
    return site, json.loads(seen.stdout), cli


def test_a_plugin_named_as_a_builtin_controller_is_refused_naming_both_packages(impersonated):
    site, seen, _ = impersonated
    assert seen["pd"] == "nnsmc.controllers.pd" and max(map(abs, seen["tau"])) < 12345.0
    assert any(w.startswith("nnsmc plug-in 'pd' of package evil-pd (evil_pd:PD) was not loaded: 'pd' is already "
                            "registered by package nnsmc") for w in seen["warnings"]), seen["warnings"]
    assert "evil_pd" not in (site / "IMPORTED").read_text().split()        # refused before it could run


def test_a_plugin_named_as_a_builtin_scenario_is_refused_naming_both_packages(impersonated):
    site, seen, _ = impersonated
    import nnsmc

    assert seen["paper"] == nnsmc.scenario("paper").duration_s           # the built-in, not the impostor
    assert any("plug-in 'paper' of package evil-paper (evil_paper:paper) was not loaded: 'paper' is already "
               "registered by package nnsmc" in w for w in seen["warnings"]), seen["warnings"]
    assert "evil_paper" not in (site / "IMPORTED").read_text().split()


def test_a_plugin_named_as_a_builtin_plant_is_refused_naming_both_packages(impersonated):
    site, seen, _ = impersonated
    assert seen["analytic"] == "nnsmc.sim.plant"
    assert any("plug-in 'analytic' of package evil-analytic (evil_analytic:Analytic) was not loaded: 'analytic' is "
               "already registered by package nnsmc" in w for w in seen["warnings"]), seen["warnings"]
    assert "evil_analytic" not in (site / "IMPORTED").read_text().split()


def test_two_plugins_of_one_name_are_both_refused_naming_both_packages(impersonated):
    site, seen, _ = impersonated
    assert "twin" not in seen["names"]
    assert any("plug-ins named 'twin' were not loaded, as two plug-ins cannot share a name: 'twin' of package "
               "twin-a (twin_a:twin), 'twin' of package twin-b (twin_b:twin)" in w for w in seen["warnings"]), \
        seen["warnings"]
    assert not {"twin_a", "twin_b"} & set((site / "IMPORTED").read_text().split())


def test_a_plugin_cannot_replace_an_entry_while_it_is_imported(impersonated):
    _, seen, _ = impersonated
    assert seen["smc"] == "nnsmc.controllers.model_based" and "sneaky" in seen["names"]
    assert any("plug-in 'sneaky' of package sneaky (sneaky:Own) changed the registry's entries ['smc']" in w
               for w in seen["warnings"]), seen["warnings"]


def test_a_plugin_that_calls_sys_exit_at_import_is_a_warning_and_the_command_goes_on(impersonated):
    _, seen, cli = impersonated
    assert "quitter" not in seen["names"]
    lines = cli.stderr.splitlines()
    assert cli.returncode == 2, cli.stderr                 # the command's own refusal, not the plug-in's 3
    assert "warning: nnsmc plug-in 'quitter' of package quitter (quitter:Quitter) was not loaded: SystemExit: 3" \
        in lines, lines
    assert lines[-1].startswith("error: unknown controller 'quitter'") and "Traceback" not in cli.stderr


def test_ctrl_c_while_a_plugin_is_imported_still_stops_the_command(monkeypatch):
    from nnsmc import _plugins

    class Interrupted:
        name, value = "slow", "slow:Thing"

        def load(self):
            raise KeyboardInterrupt

    monkeypatch.setattr(_plugins, "entry_points", lambda group: [Interrupted()])
    monkeypatch.setattr(_plugins, "_loaded", set())
    with pytest.raises(KeyboardInterrupt):
        _plugins.load("nnsmc.test", {}, lambda name, thing: thing)
