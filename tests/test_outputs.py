"""Output places are checked before any work: fresh folders, --force, writable files, one writer a folder."""

from __future__ import annotations

import multiprocessing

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
