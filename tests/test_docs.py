"""The docs match the code: the README's quick start, its example file, CI's command."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from nnsmc.experiment import ExperimentConfig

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


def test_readme_sweep_example_is_the_shipped_smoke_sweep_and_every_shipped_sweep_is_valid():
    from nnsmc.sweeps.spec import Sweep

    readme = (ROOT / "README.md").read_text()
    block = _blocks(readme, "toml")[1]
    assert tomllib.loads(block) == tomllib.loads((ROOT / "examples" / "sweep-smoke.toml").read_text())
    assert len(Sweep.from_dict(tomllib.loads(block)).runs()) == 8
    from nnsmc.sweeps.run import validate

    studies = sorted((ROOT / "examples").glob("study-*.toml"))
    assert len(studies) >= 7
    for path in studies:
        sweep = Sweep.from_toml(path)
        validate(sweep, sweep.runs())          # every run of every shipped study is a valid experiment
        stated = re.search(r"\(([\d,]+) runs\)", path.read_text())   # the size its header comment gives
        assert stated and int(stated.group(1).replace(",", "")) == len(sweep.runs()), path.name
