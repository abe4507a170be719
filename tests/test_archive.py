"""Archives bounded before they are read (_archive.py): a controller state file or a result whose
members declare more than the loader expects, or more than their zip entries hold, is refused from
its directory and headers, naming the file, before any member is inflated (issue 24, class 4)."""

from __future__ import annotations

import json
import tracemalloc
import zipfile

import numpy as np
import pytest
from numpy.lib import format as npy

import nnsmc
from nnsmc.analysis.result import SCALAR_SERIES, SERIES

GIB_OF_FLOAT64 = (2 ** 27,)          # 1 GiB of zeros, deflated to about 4.7 MB


class Declared:
    """A member written as a header declaring `shape` of `descr`, then `data` bytes (None: as many
    zero bytes as the header declares, streamed)."""

    def __init__(self, shape: tuple[int, ...], descr: str = "<f8", data: bytes | None = None) -> None:
        self.shape, self.descr, self.data = shape, descr, data


def _write_npz(path, members: dict) -> None:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as archive:
        for name, member in members.items():
            with archive.open(f"{name}.npy", "w", force_zip64=True) as stream:
                if not isinstance(member, Declared):
                    npy.write_array(stream, np.asarray(member), allow_pickle=False)
                    continue
                npy.write_array_header_1_0(stream, {"descr": member.descr, "fortran_order": False,
                                                    "shape": member.shape})
                if member.data is not None:
                    stream.write(member.data)
                    continue
                left, chunk = int(np.prod(member.shape)) * np.dtype(member.descr).itemsize, bytes(2 ** 24)
                while left:
                    stream.write(chunk[:min(left, len(chunk))])
                    left -= min(left, len(chunk))


def _members(path) -> dict:
    with np.load(path) as data:
        return dict(data)


def _peak_bytes(call) -> int:
    """Peak of the memory traced while call() runs (NumPy's arrays included)."""
    tracemalloc.start()
    try:
        call()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def _refused_cheaply(call, match: str) -> None:
    def refused():
        with pytest.raises(nnsmc.ConfigError, match=match):
            call()
    assert _peak_bytes(refused) < 20e6


@pytest.fixture
def state_file(tmp_path, robot):
    ctrl = nnsmc.make_controller("cnnsmc", robot, hidden=7)
    return ctrl, _members(ctrl.save_state(tmp_path / "s.npz"))


@pytest.fixture
def result_members():
    n = 5
    arrays = {name: np.zeros(n if name in SCALAR_SERIES else (n, 3)) for name in SERIES}
    return dict(arrays, meta=np.array(json.dumps({"format_version": 1, "status": "completed"})))


@pytest.mark.slow
def test_a_state_file_holding_a_deflated_gigabyte_is_refused_before_it_is_inflated(state_file, tmp_path):
    ctrl, members = state_file
    path = tmp_path / "bomb.npz"
    _write_npz(path, dict(members, w_out=Declared(GIB_OF_FLOAT64)))
    assert path.stat().st_size < 8e6
    _refused_cheaply(lambda: ctrl.load_state(path),
                     rf"{path}: array w_out has shape \(134217728,\) and type float64, expected float64 of "
                     rf"shape \(1, 6, 8\)")


@pytest.mark.slow
def test_a_result_holding_a_deflated_gigabyte_is_refused_before_it_is_inflated(result_members, tmp_path):
    path = tmp_path / "bomb.npz"
    _write_npz(path, dict(result_members, tau=Declared(GIB_OF_FLOAT64)))
    _refused_cheaply(lambda: nnsmc.Result.load(path), rf"{path}: series tau has shape \(134217728,\)")


def test_the_good_archives_still_load(state_file, result_members, tmp_path):
    ctrl, members = state_file
    _write_npz(tmp_path / "state.npz", members)
    ctrl.load_state(tmp_path / "state.npz")
    _write_npz(tmp_path / "result.npz", result_members)
    assert nnsmc.Result.load(tmp_path / "result.npz").tau.shape == (5, 3)


@pytest.mark.parametrize("name", ["w_out", "meta"])
def test_a_header_declaring_more_than_its_entry_holds_is_refused(state_file, name, tmp_path):
    ctrl, members = state_file
    path = tmp_path / "lying.npz"
    declared = Declared((2 ** 40,), data=bytes(64)) if name == "w_out" else Declared((), "<U268435456", bytes(64))
    _write_npz(path, dict(members, **{name: declared}))
    _refused_cheaply(lambda: ctrl.load_state(path),
                     rf"{path} is not a readable nnsmc controller state: array {name} declares \d+ bytes .* but its "
                     rf"entry holds 64")


def test_metadata_that_is_not_short_json_text_is_refused(result_members, tmp_path):
    path = tmp_path / "long.npz"
    _write_npz(path, dict(result_members, meta=Declared((), "<U2000000")))      # 8 MB of text
    _refused_cheaply(lambda: nnsmc.Result.load(path),
                     rf"{path} is not a readable nnsmc result: meta is not JSON text of at most 1000000 characters")
    _write_npz(path, dict(result_members, meta=np.zeros(3)))
    with pytest.raises(nnsmc.ConfigError, match="meta is not JSON text"):
        nnsmc.Result.load(path)


def test_a_member_of_python_objects_is_refused_unread(result_members, tmp_path):
    path = tmp_path / "objects.npz"
    _write_npz(path, dict(result_members, t=Declared((5,), "|O", bytes(40))))
    with pytest.raises(nnsmc.ConfigError, match=rf"{path}: array t holds Python objects, which nnsmc never loads"):
        nnsmc.Result.load(path)


def test_an_oversized_header_is_refused_unread(result_members, tmp_path):
    path = tmp_path / "header.npz"
    _write_npz(path, {name: values for name, values in result_members.items() if name != "t"})
    with zipfile.ZipFile(path, "a") as archive:
        archive.writestr("t.npy", b"\x93NUMPY\x02\x00" + (2 ** 31).to_bytes(4, "little") + b"{")
    with pytest.raises(nnsmc.ConfigError,
                       match=rf"{path} is not a readable nnsmc result: .*header of 2147483648 bytes"):
        nnsmc.Result.load(path)


def test_a_rehearsal_period_log_of_mismatched_lengths_is_refused_unread(tmp_path):
    from nnsmc.realtime.timing import PeriodLog

    log = PeriodLog.empty(4)
    log.save(tmp_path / "periods.npz")
    assert PeriodLog.load(tmp_path / "periods.npz").periods == 4
    members = dict(_members(tmp_path / "periods.npz"), missed=Declared(GIB_OF_FLOAT64, "|b1"))
    _write_npz(tmp_path / "bomb.npz", members)
    _refused_cheaply(lambda: PeriodLog.load(tmp_path / "bomb.npz"),
                     rf"{tmp_path / 'bomb.npz'} is not a rehearsal period log")
