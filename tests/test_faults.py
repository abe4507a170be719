"""Fault injection on real sweep processes: Ctrl-C twice, SIGTERM and SIGKILL of the main process,
each followed by a rerun, end with exactly the planned runs, no process and no temporary folder
left; a scheduler that accepts the connection and never answers fails within its timeout.

The figures of the last run are in docs/RELIABILITY.md (printed with `pytest -s`)."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from nnsmc.cli import main

pytestmark = pytest.mark.slow  # killed and interrupted sweeps rerun

RUNS = 16
SWEEP = f"""
[base]
controller = "pd"
[base.plant]
name = "mujoco"             # the Python loop: about 0.3 s a run, long enough to be interrupted
[base.scenario]
name = "hold"
duration_s = 1.5
[grid]
seed = {list(range(RUNS))}
"""
STOP_WITHIN_S = 30.0     # a bound on a clean stop, not a speed: the machine may be busy (RELIABILITY.md, class 9)


def _rows(out: Path) -> int:
    path = out / "rows.jsonl"
    return path.read_bytes().count(b"\n") if path.exists() else 0


def _processes_marked(token: str) -> list[int]:
    """Processes (other than zombies) whose environment holds the token: the sweep and its workers."""
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            if token.encode() in (proc / "environ").read_bytes() and \
                    (proc / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z":
                found.append(int(proc.name))
        except OSError:
            continue
    return found


def _until(condition, timeout_s: float, what: str) -> float:
    started = time.monotonic()
    while not condition():
        assert time.monotonic() - started < timeout_s, f"timed out waiting for {what}"
        time.sleep(0.05)
    return time.monotonic() - started


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_interrupted_and_killed_sweeps_complete_exactly_on_rerun(tmp_path):
    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text(SWEEP)
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    tmp.mkdir()
    token = f"NNSMC_FAULT_TEST={uuid.uuid4().hex}"
    env = {**os.environ, "TMPDIR": str(tmp), token.split("=")[0]: token.split("=")[1]}
    command = [sys.executable, "-m", "nnsmc.cli", "sweep", str(sweep_file), "--out", str(out), "--workers", "2"]

    def launch():
        return subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                start_new_session=True)

    def interrupt(process, send) -> tuple[float, str]:
        before = _rows(out)
        _until(lambda: _rows(out) >= before + 1, 120, "a new row")
        started = time.monotonic()
        send(process)
        stderr = process.communicate(timeout=60)[1].decode()
        return time.monotonic() - started, stderr

    def ctrl_c_twice(process):      # a terminal's Ctrl-C reaches the whole process group
        os.killpg(process.pid, signal.SIGINT)
        time.sleep(0.1)
        os.killpg(process.pid, signal.SIGINT)

    figures = {}
    for name, send, status in [("SIGINT twice", ctrl_c_twice, 130),
                               ("SIGTERM", lambda p: p.send_signal(signal.SIGTERM), 130),
                               ("SIGKILL", lambda p: p.send_signal(signal.SIGKILL), -signal.SIGKILL)]:
        process = launch()
        seconds, stderr = interrupt(process, send)
        assert process.returncode == status, (name, stderr)
        assert "Traceback" not in stderr, (name, stderr)
        gone = _until(lambda: not _processes_marked(token), 30, f"every process to end after {name}")
        if status == 130:     # a clean stop writes the table of every finished run
            assert seconds < STOP_WITHIN_S, (name, seconds)
            table = pd.read_parquet(out / "sweep.parquet")
            assert len(table) == len({json.loads(line)["run"] for line in
                                      (out / "rows.jsonl").read_text().splitlines()})
        figures[name] = {"exit_s": round(seconds, 2), "processes_gone_after_s": round(gone, 2),
                         "rows_so_far": _rows(out)}

    final = launch()
    stdout, stderr = final.communicate(timeout=300)
    assert final.returncode == 0, stderr.decode()
    table = pd.read_parquet(out / "sweep.parquet")
    assert sorted(table["run"]) == list(range(RUNS))             # exactly the planned runs, once each
    assert (table["error"] == "").all()
    assert not _processes_marked(token)
    assert sorted(p.name for p in tmp.iterdir()) == []            # no temporary folder left behind
    print("\nfault injection:", json.dumps(figures), f"rows written in all: {_rows(out)} for {RUNS} runs")


def test_a_silent_scheduler_fails_within_its_timeout(tmp_path):
    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text(SWEEP)
    with socket.socket() as listener:     # the kernel accepts the connection; nothing ever answers
        listener.bind(("127.0.0.1", 0))
        listener.listen()
        address = f"tcp://127.0.0.1:{listener.getsockname()[1]}"
        started = time.monotonic()
        result = CliRunner().invoke(main, ["sweep", str(sweep_file), "--scheduler", address,
                                           "--out", str(tmp_path / "out")])
        seconds = time.monotonic() - started
    assert result.exit_code == 2
    assert result.stderr.startswith("error: cannot reach the Dask scheduler") and "5 s" in result.stderr
    assert seconds < 5.0 + 25.0, seconds        # bounded: the 5 s handshake timeout, and validating the file
                                                # and importing Dask on a machine that may be busy
    assert not (tmp_path / "out").exists()
    print(f"\nsilent scheduler: refused after {seconds:.1f} s")


def test_a_stop_while_waiting_on_futures_is_raised_between_waits_not_inside_threadings_locks():
    """A KeyboardInterrupt raised inside threading.Condition.wait can leave its lock released, and the
    `with` around it then fails with "release unlocked lock" (exit status 1 instead of 130, seen on a
    loaded machine): wait_stoppable holds the stop and raises it where no lock is half held."""
    import threading
    import traceback
    from concurrent.futures import Future

    from nnsmc.interrupts import stop_requests, wait_stoppable

    never = Future()
    timer = threading.Timer(0.25, os.kill, (os.getpid(), signal.SIGINT))
    with stop_requests():
        timer.start()
        started = time.monotonic()
        with pytest.raises(KeyboardInterrupt) as stopped:
            wait_stoppable({never})
    waited = time.monotonic() - started
    innermost = traceback.extract_tb(stopped.value.__traceback__)[-1]
    assert innermost.filename.endswith("interrupts.py") and innermost.name == "_stops_held", innermost
    assert 0.2 < waited < 2.0, waited
