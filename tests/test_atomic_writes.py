"""Reports, summaries, tables and figures are written whole or not at all, and a full disk names the
file (_atomic.replacing): simulated by a file whose writes fail with ENOSPC after a few bytes."""

from __future__ import annotations

import errno
import json
import os

import pandas as pd
import pytest
from click.testing import CliRunner

import nnsmc._atomic as atomic
from nnsmc._atomic import write_file
from nnsmc.cli import main

FULL = os.strerror(errno.ENOSPC)


class _FillingFile:
    """A file that takes a few bytes and then fails as a full disk does."""

    def __init__(self, file) -> None:
        self._file = file

    def write(self, data):
        self._file.write(data[:3])
        self._file.flush()
        raise OSError(errno.ENOSPC, FULL)

    def __getattr__(self, name):
        return getattr(self._file, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._file.close()


@pytest.fixture
def full_disk(monkeypatch):
    """full_disk(name, after=0): writes of the file `name` fail with ENOSPC, from its (after+1)-th
    writing on (in this process and in figure workers forked from it)."""
    def arm(name: str, after: int = 0) -> None:
        seen = []

        def opening(fd, mode, **kwargs):
            file = open(fd, mode, **kwargs)
            if os.readlink(f"/proc/self/fd/{fd}").endswith(f"/.{name}.{os.getpid()}.tmp"):
                seen.append(fd)
                if len(seen) > after:
                    return _FillingFile(file)
            return file
        monkeypatch.setattr(atomic, "open", opening, raising=False)
    return arm


def _leftovers(folder):
    return sorted(p.name for p in folder.rglob(".*.tmp"))


def test_a_full_disk_names_the_file_and_keeps_the_earlier_one(tmp_path, full_disk):
    path = tmp_path / "report.md"
    write_file(path, "the earlier, complete report\n")
    full_disk("report.md")
    with pytest.raises(OSError) as raised:
        write_file(path, "a new report " * 1000)
    assert raised.value.errno == errno.ENOSPC and raised.value.filename == str(path)
    assert path.read_text() == "the earlier, complete report\n"
    assert _leftovers(tmp_path) == []
    full_disk("new.bin")
    with pytest.raises(OSError, match=FULL):
        write_file(tmp_path / "new.bin", b"bytes too")
    assert not (tmp_path / "new.bin").exists() and _leftovers(tmp_path) == []


def test_a_written_file_has_the_usual_permissions(tmp_path):
    path = write_file(tmp_path / "summary.json", "{}\n")
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask


def _refused_naming(result, path):
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()     # the progress bar's, then the error
    assert [line for line in lines if "error" in line] == [f"error: {path}: {FULL}"], result.stderr
    assert lines[-1].startswith("error: ") and "Traceback" not in result.stderr


@pytest.mark.parametrize("name", ["summary.md", "report.html", "pd_joints.png"])
@pytest.mark.slow
def test_a_command_on_a_full_disk_names_the_file_and_leaves_no_part_of_it(tmp_path, full_disk, name):
    out = tmp_path / "out"
    full_disk(name)
    result = CliRunner().invoke(main, ["demo", "--duration", "4", "--out", str(out)])
    _refused_naming(result, out / name)
    assert not (out / name).exists()
    assert _leftovers(out) == []
    assert json.loads((out / "summary.json").read_text())["controllers"]["pd"]["diverged"] is False


@pytest.mark.slow
def test_a_summary_that_cannot_be_rewritten_stays_the_earlier_complete_one(tmp_path, full_disk):
    out = tmp_path / "out"
    full_disk("summary.json", after=1)       # the first controller's summary is written, the second's is not
    result = CliRunner().invoke(main, ["reproduce", "--controllers", "pd,ctc", "--duration", "21", "--out", str(out)])
    _refused_naming(result, out / "summary.json")
    assert list(json.loads((out / "summary.json").read_text())["controllers"]) == ["pd"]
    assert _leftovers(out) == []


def test_a_sweep_table_on_a_full_disk_keeps_the_rows_and_names_the_table(tmp_path, full_disk):
    from nnsmc.studies.sweeps.spec import Sweep
    from nnsmc.studies.sweeps.store import SweepStore

    pytest.importorskip("pyarrow")
    spec = Sweep.from_dict({"base": {"controller": "pd", "scenario": {"name": "ptp", "duration_s": 4.0}},
                            "grid": {"seed": [0, 1]}})
    store = SweepStore(tmp_path, spec)
    store.append({"run": 0, "seed": 0, "error": ""})
    store.write_tables()
    earlier = (tmp_path / "sweep.parquet").read_bytes()
    store.append({"run": 1, "seed": 1, "error": ""})
    full_disk("sweep.parquet")
    with pytest.raises(OSError) as raised:
        store.write_tables()
    assert raised.value.filename == str(tmp_path / "sweep.parquet")
    assert (tmp_path / "sweep.parquet").read_bytes() == earlier
    assert [r["run"] for r in store.rows()] == [0, 1]
    assert _leftovers(tmp_path) == []


@pytest.mark.slow
def test_a_sweep_report_on_a_full_disk_names_it_and_leaves_no_empty_file(tmp_path, full_disk):
    pytest.importorskip("pyarrow")
    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text('[base]\ncontroller = "pd"\n[base.scenario]\nname = "ptp"\nduration_s = 4.0\n'
                          '[grid]\nseed = [0, 1]\n')
    out = tmp_path / "out"
    full_disk("report.md")
    result = CliRunner().invoke(main, ["sweep", str(sweep_file), "--out", str(out), "--workers", "1"])
    _refused_naming(result, out / "report.md")
    assert not (out / "report.md").exists() and _leftovers(out) == []
    assert len(pd.read_parquet(out / "sweep.parquet")) == 2      # the finished runs are kept
