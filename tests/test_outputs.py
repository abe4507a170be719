"""Output places are checked before any work: fresh folders, --force, writable files, one writer a folder."""

from __future__ import annotations

import multiprocessing
import os
from pathlib import Path

import pytest
from click.testing import CliRunner

from nnsmc.cli import main
from nnsmc.errors import ConfigError
from nnsmc.studies.outputs import MARKER, FolderLock, check_file, claim_folder


def _refused(result, *words):
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert all(w in lines[0] for w in words), lines[0]


@pytest.mark.parametrize("command", [["reproduce", "--controllers", "pd"], ["compare", "--controllers", "pd"],
                                     ["demo"]])
def test_a_non_empty_folder_is_refused_without_force_before_any_run(tmp_path, command):
    out = tmp_path / "out"
    out.mkdir()
    (out / "earlier.npz").write_text("an earlier run")
    _refused(CliRunner().invoke(main, [*command, "--out", str(out)]), "not empty", "--force")
    assert sorted(p.name for p in out.iterdir()) == ["earlier.npz"]


def test_force_replaces_an_earlier_output_and_nothing_else(tmp_path):
    out = tmp_path / "out"
    claim_folder(out)
    (out / "cnnsmc.npz").write_text("earlier")
    (out / "paper").mkdir()
    claim_folder(out, force=True)
    assert sorted(p.name for p in out.iterdir()) == [MARKER]
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("precious")
    with pytest.raises(ConfigError, match="holds no output of nnsmc"):
        claim_folder(foreign, force=True)
    assert (foreign / "thesis.tex").read_text() == "precious"


def test_output_places_that_cannot_be_written_are_refused_before_the_work(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    runner = CliRunner()
    _refused(runner.invoke(main, ["reproduce", "--controllers", "pd", "--out", str(blocker / "out")]),
             "cannot write")
    _refused(runner.invoke(main, ["bench", "--out", str(blocker / "b.json"), "--no-startup"]), "cannot write")
    _refused(runner.invoke(main, ["bench", "--out", str(tmp_path), "--no-startup"]), "is a directory")
    check_file(tmp_path / "new" / "b.json")
    assert not (tmp_path / "new" / "b.json").exists()


def _hold_lock(folder, ready, release):
    with FolderLock(folder):
        ready.set()
        release.wait(30)


@pytest.mark.slow
def test_a_locked_folder_is_refused_naming_its_holder(tmp_path):
    context = multiprocessing.get_context("spawn")
    ready, release = context.Event(), context.Event()
    holder = context.Process(target=_hold_lock, args=(tmp_path, ready, release))
    holder.start()
    try:
        assert ready.wait(30)
        with pytest.raises(ConfigError, match=f"in use by another nnsmc process .*{holder.pid}"):
            with FolderLock(tmp_path):
                pass
    finally:
        release.set()
        holder.join(30)
    with FolderLock(tmp_path):     # free again once its holder ended
        pass


RUN_FILE = 'controller = "pd"\n[scenario]\nname = "ptp"\nduration_s = 4.0\n'
SWEEP_FILE = '[base]\ncontroller = "pd"\n[base.scenario]\nname = "ptp"\nduration_s = 4.0\n[grid]\nseed = [0, 1]\n'
EVERY_COMMAND = {"demo": ["demo"], "reproduce": ["reproduce", "--controllers", "pd"],
                 "compare": ["compare", "--controllers", "pd"], "run": ["run", "{dir}/run.toml"],
                 "sweep": ["sweep", "{dir}/sweep.toml"], "tune": ["tune", "--controllers", "pd"],
                 "bench": ["bench", "--no-startup"],
                 "rehearse": ["rehearse", "--controller", "pd", "--scenario", "ptp"]}


@pytest.fixture
def no_work_may_start(monkeypatch):
    def tripwire(*args, **kwargs):
        raise AssertionError("the work started before the output place was checked")
    for target in ["nnsmc.studies.configuration.simulate", "nnsmc.studies.bench.run_benchmarks",
                   "nnsmc.studies.sweeps.run.run_sweep", "nnsmc.studies.tuning.tune",
                   "nnsmc.realtime.rehearsal.ControllerProcess"]:
        monkeypatch.setattr(target, tripwire)


def _unwritable(tmp_path):
    """A place where no folder can be made: a read-only folder, or for root (whom permissions do not
    stop) a place in /sys."""
    if os.geteuid() == 0:
        return Path("/sys/nnsmc-test-out")
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    return locked / "out"


@pytest.mark.parametrize("place", ["under a file", "unwritable"])
@pytest.mark.parametrize("command", sorted(EVERY_COMMAND))
def test_every_command_checks_its_output_place_before_any_work(tmp_path, no_work_may_start, command, place):
    (tmp_path / "run.toml").write_text(RUN_FILE)
    (tmp_path / "sweep.toml").write_text(SWEEP_FILE)
    (tmp_path / "a-file").write_text("")
    out = tmp_path / "a-file" / "sub" if place == "under a file" else _unwritable(tmp_path)
    before = sorted(tmp_path.rglob("*"))
    args = [a.format(dir=tmp_path) for a in EVERY_COMMAND[command]]
    _refused(CliRunner().invoke(main, [*args, "--out", str(out)]), "cannot write")
    assert sorted(tmp_path.rglob("*")) == before and not out.exists()


def test_a_refused_bench_makes_no_folder_for_its_out(tmp_path, no_work_may_start):
    robot = tmp_path / "arm.urdf"
    robot.write_text('<robot name="x"><link name="a"/></robot>')
    out = tmp_path / "new" / "b.json"
    result = CliRunner().invoke(main, ["bench", "--no-startup", "--robot", str(robot), "--out", str(out)])
    _refused(result)
    assert not (tmp_path / "new").exists()
