"""What the native engines print (nnsmc._engine_output): caught at the file descriptors, and MuJoCo
writes no MUJOCO_LOG.TXT into the working directory (issue 24, class 6)."""

from __future__ import annotations

import ctypes
import os

import mujoco
import numpy as np

from nnsmc._engine_output import BRIEF_CHARS, captured


def test_captured_catches_c_level_stdout_and_stderr_and_restores_them(capfd):
    libc = ctypes.CDLL(None)
    with captured() as printed:
        libc.printf(b"buffered by C stdio\n")      # flushed by captured, not lost or leaked later
        os.write(2, b"straight to  fd 2\n" + b"x" * 400)
    print("after")
    assert printed.text.startswith("buffered by C stdio straight to fd 2 xxx")
    assert len(printed.brief()) == BRIEF_CHARS and printed.brief().endswith("...")
    assert capfd.readouterr() == ("after\n", "")


def test_mujoco_warnings_write_no_log_file_in_the_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    model = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body><joint/><geom size=".1"/></body>'
                                           '</worldbody></mujoco>')
    data = mujoco.MjData(model)
    data.qvel[:] = np.nan
    with captured() as printed:
        mujoco.mj_step(model, data)                 # "Nan, Inf or huge value in QVEL": a warning
    assert "Nan, Inf or huge value in QVEL" in printed.text
    assert list(tmp_path.iterdir()) == []
