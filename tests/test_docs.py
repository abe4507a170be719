"""The docs match the code: the README's quick start, its example file, CI's command, every code
block of the README and docs/, and the README's command table against the commands' options."""

from __future__ import annotations

import re
import shlex
import tomllib
from pathlib import Path

import click
import numpy as np
import pytest

import nnsmc
from nnsmc.cli import main
from nnsmc.studies.configuration import ExperimentConfig

ROOT = Path(__file__).resolve().parents[1]


def _blocks(text: str, lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", text, flags=re.S)


def test_quick_start_is_two_commands_and_ci_runs_the_second():
    readme = (ROOT / "README.md").read_text()
    quick = readme.split("## Quick start", 1)[1]
    commands = [line for line in _blocks(quick, "sh")[0].splitlines() if line.strip()]
    assert len(commands) == 2
    assert "nnsmc reproduce" in commands[0]
    assert commands[1] in (ROOT / ".ci" / "run").read_text()


def test_readme_example_is_the_shipped_example_and_is_valid():
    readme = (ROOT / "README.md").read_text()
    block = _blocks(readme, "toml")[0]
    shipped = (ROOT / "examples" / "cnnsmc.toml").read_text()
    assert tomllib.loads(block) == tomllib.loads(shipped)
    config = ExperimentConfig.from_dict(tomllib.loads(block))
    assert config.controller == "cnnsmc"


@pytest.mark.slow
def test_readme_sweep_example_is_the_shipped_smoke_sweep_and_every_shipped_sweep_is_valid():
    from nnsmc.studies.sweeps.spec import Sweep

    readme = (ROOT / "README.md").read_text()
    block = _blocks(readme, "toml")[1]
    assert tomllib.loads(block) == tomllib.loads((ROOT / "examples" / "sweep-smoke.toml").read_text())
    assert len(Sweep.from_dict(tomllib.loads(block)).runs()) == 8
    from nnsmc.studies.sweeps.run import validate

    studies = sorted((ROOT / "examples").glob("study-*.toml"))
    assert len(studies) >= 7
    for path in studies:
        sweep = Sweep.from_toml(path)
        validate(sweep, sweep.runs())          # every run of every shipped study is a valid experiment
        stated = re.search(r"\(([\d,]+) runs\)", path.read_text())   # the size its header comment gives
        assert stated and int(stated.group(1).replace(",", "")) == len(sweep.runs()), path.name


DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _all_blocks(lang: str) -> list[tuple[str, str]]:
    return [(path.name, block) for path in DOCS for block in _blocks(path.read_text(), lang)]


@pytest.mark.parametrize("name, code", _all_blocks("python"),
                         ids=[f"{n}-{i}" for i, (n, _) in enumerate(_all_blocks("python"))])
def test_every_python_block_of_the_docs_runs(name, code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)                 # blocks that write files write them here
    exec(compile(code, f"{name} (code block)", "exec"), {"__name__": "__docs__"})


def test_every_toml_block_of_the_docs_is_a_valid_experiment_sweep_or_plugin_declaration():
    from nnsmc.studies.sweeps.spec import Sweep

    blocks = _all_blocks("toml")
    assert blocks
    plugin = tomllib.loads((ROOT / "examples" / "nnsmc-plugin-example" / "pyproject.toml").read_text())
    for name, block in blocks:
        data = tomllib.loads(block)
        if "project" in data:                    # the example plug-in's entry points, as it declares them
            assert data["project"]["entry-points"] == plugin["project"]["entry-points"]
        elif "base" in data:
            Sweep.from_dict(data, source=name)
        else:
            ExperimentConfig.from_dict(data, source=name)


def _nnsmc_commands(text: str) -> list[list[str]]:
    """Every `nnsmc ...` invocation in the sh blocks of a text (comments and shell plumbing cut)."""
    commands = []
    for block in _blocks(text, "sh"):
        for line in block.splitlines():
            for part in re.split(r"&&|;", line.split("#", 1)[0]):
                words = shlex.split(part)
                if words and words[0].endswith("nnsmc") and words[0] != "nnsmc.toml":
                    commands.append(words[1:])
    return commands


def test_every_command_in_the_docs_parses():
    commands = [c for path in DOCS for c in _nnsmc_commands(path.read_text())]
    assert ["reproduce"] in commands
    for args in commands:
        sub = main.commands[args[0]]
        sub.make_context(args[0], args[1:])      # raises on an unknown option or a bad value


def _table_options(readme: str) -> dict[str, set[str]]:
    table = readme.split("| command | what it does |", 1)[1].split("\n\n", 1)[0]
    rows = re.findall(r"^\| `nnsmc (\w+)([^`]*)`", table, flags=re.M)
    return {command: set(re.findall(r"--[\w-]+", usage)) for command, usage in rows}


def test_the_readme_command_table_lists_every_command_and_option():
    documented = _table_options((ROOT / "README.md").read_text())
    assert set(documented) == set(main.commands)
    for name, command in main.commands.items():
        if isinstance(command, click.Group):         # `nnsmc drive franka`: the row gives its one subcommand's
            (command,) = command.commands.values()
        options = {opt for param in command.params for opt in param.opts if opt.startswith("--")} - {"--help"}
        assert documented[name] == options, name


def test_the_example_experiment_names_every_registered_controller():
    from nnsmc import controller_names

    first = (ROOT / "examples" / "cnnsmc.toml").read_text().split("controller =", 1)[1].splitlines()[0]
    assert all(re.search(rf"\b{n}\b", first) for n in controller_names())


def test_the_simulation_doc_names_every_registered_scenario():
    from nnsmc import scenario_names

    text = (ROOT / "docs" / "SIMULATION.md").read_text()
    assert all(f"| `{n}` |" in text for n in scenario_names())


@pytest.mark.slow
def test_the_first_quick_start_command_needs_no_optional_extra(tmp_path):
    """`pip install -e .` then `nnsmc reproduce`: nothing that only an extra installs is imported."""
    import subprocess
    import sys

    code = ("import sys\n"
            "for m in ('scipy', 'dask', 'distributed', 'pyarrow', 'gymnasium', 'xarray', 'selenium', 'pytest'):\n"
            "    sys.modules[m] = None\n"
            "from nnsmc.cli import main\n"
            f"main(['reproduce', '--controllers', 'pd', '--duration', '21', '--out', {str(tmp_path / 'out')!r}])\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "out" / "summary.md").is_file()


def test_the_elbow_inertia_ratios_results_quotes_are_those_of_the_payloads_paper_runs():
    text = " ".join((ROOT / "docs" / "RESULTS.md").read_text().split())
    for name in ("direct-drive", "puma560"):
        robot = nnsmc.builtin_robot(name)
        payload = max(c.payload.mass_kg for c in nnsmc.scenario("paper", robot=robot).payload_changes)
        q = np.ones(3)
        ratio = nnsmc.mass_matrix(robot.with_payload(payload), q)[2, 2] / nnsmc.mass_matrix(robot, q)[2, 2]
        assert f"{ratio:.1f}× " in text and f"{payload:.3g} kg `paper`" in text, (name, ratio, payload)


def test_every_paper_si_run_diverges_when_results_says_it_does():
    text = " ".join((ROOT / "docs" / "RESULTS.md").read_text().split())
    for name in ("direct-drive", "puma560"):
        robot = nnsmc.builtin_robot(name)
        times = []
        for controller in ("cnnsmc", "dnnsmc", "scnnsmc", "sdnnsmc"):
            result = nnsmc.simulate(robot, nnsmc.make_controller(controller, robot, 0, preset="paper-si"),
                                    nnsmc.scenario("paper", robot=robot))
            assert result.meta["status"] == "aborted", (name, controller)
            times.append(f"{controller.upper()} at {result.t[-1]:.1f} s")
        assert ", ".join(times[:3]) + ", " + times[3] in text, (name, times)
