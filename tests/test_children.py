"""No child outlives its parent: figure workers, the rehearsal's controller and load processes die with
the nnsmc process that started them, even when it is killed with SIGKILL; figure workers end at
SIGTERM; a process forked while a folder's lock is held does not keep the lock (a rerun takes it)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import uuid
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import pytest

from nnsmc.analysis.plotting import FigureQueue
from nnsmc.interrupts import stop_requests
from nnsmc.studies.outputs import FolderLock

pytestmark = [pytest.mark.slow,  # commands killed mid-run, their children watched
              pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")]

RUN = """
controller = "pd"
[scenario]
name = "ptp"
duration_s = 4.0
"""
SWEEP = """
[base]
controller = "pd"
[base.scenario]
name = "ptp"
duration_s = 4.0
[grid]
seed = [0, 1]
"""
GONE_WITHIN_S = 60.0     # generous: the machine may be busy; the kernel ends them at once


def _stat(pid: int) -> tuple[str, int] | None:
    """(state, parent pid) of a process, None if it has gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return fields[0], int(fields[1])


def _alive(pid: int) -> bool:
    stat = _stat(pid)
    return stat is not None and stat[0] != "Z"


def _marked(token: str) -> list[int]:
    """Live processes whose environment holds the token: a command and everything it started."""
    found = []
    for proc in Path("/proc").iterdir():
        try:
            if proc.name.isdigit() and token.encode() in (proc / "environ").read_bytes() and _alive(int(proc.name)):
                found.append(int(proc.name))
        except OSError:
            continue
    return found


def _forked_children(pid: int) -> list[int]:
    """Children of `pid` forked without exec (their command line is the parent's): figure workers."""
    try:
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return []
    found = []
    for proc in Path("/proc").iterdir():
        try:
            if proc.name.isdigit() and (_stat(int(proc.name)) or ("", 0))[1] == pid \
                    and (proc / "cmdline").read_bytes() == cmdline:
                found.append(int(proc.name))
        except OSError:
            continue
    return found


def _until(condition, timeout_s: float, what: str):
    started = time.monotonic()
    while not (value := condition()):
        assert time.monotonic() - started < timeout_s, f"timed out waiting for {what}"
        time.sleep(0.01)
    return value


def _marked_env(tmp_path) -> tuple[str, dict[str, str]]:
    token = f"NNSMC_CHILDREN_TEST={uuid.uuid4().hex}"
    return token, {**os.environ, "TMPDIR": str(tmp_path), token.split("=")[0]: token.split("=")[1]}


def _kill_all(token: str) -> None:
    for pid in _marked(token):
        os.kill(pid, signal.SIGKILL)


@pytest.mark.parametrize("command", ["run", "sweep"])
def test_a_command_killed_while_drawing_figures_leaves_no_process_and_the_rerun_works(tmp_path, command):
    config = tmp_path / f"{command}.toml"
    config.write_text(RUN if command == "run" else SWEEP)
    out = tmp_path / "out"
    token, env = _marked_env(tmp_path)
    argv = [sys.executable, "-m", "nnsmc.cli", command, str(config), "--out", str(out),
            *(["--workers", "1"] if command == "sweep" else ["--force"])]
    process = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               start_new_session=True)
    try:
        _until(lambda: _forked_children(process.pid) or process.poll() is not None, 600, "the figure workers")
        assert process.poll() is None, process.stderr.read().decode()
        process.send_signal(signal.SIGKILL)
        assert process.wait(60) == -signal.SIGKILL
        _until(lambda: not _marked(token), GONE_WITHIN_S, "every process of the killed command to end")
        if command == "sweep":
            with FolderLock(out):     # no child of the dead sweep holds the folder's lock
                pass
        rerun = subprocess.run(argv, env=env, capture_output=True, timeout=600)
        assert rerun.returncode == 0, rerun.stderr.decode()
        assert "in use by another" not in rerun.stderr.decode()
        assert (out / ("summary.md" if command == "run" else "report.md")).is_file()
    finally:
        process.kill()
        process.wait(60)
        _kill_all(token)


HOLDER = """
import os, sys, time
from pathlib import Path
from nnsmc.studies.outputs import FolderLock

lock = FolderLock(Path(sys.argv[1])).__enter__()
child = os.fork()
if child == 0:              # a plain fork that lives on, as a figure worker would without dying with us
    time.sleep(120)
    os._exit(0)
print(child, flush=True)
time.sleep(120)
"""


def test_a_process_forked_under_a_lock_does_not_keep_it_after_the_holder_is_killed(tmp_path):
    folder = tmp_path / "sweep"
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(folder)], stdout=subprocess.PIPE)
    child = int(holder.stdout.readline())
    try:
        holder.kill()
        holder.wait(60)
        assert _alive(child)
        with FolderLock(folder):        # before: "in use by another nnsmc process", naming the dead holder
            pass
    finally:
        holder.kill()
        os.kill(child, signal.SIGKILL)


def _slow_figure():
    time.sleep(120)


def test_figure_workers_end_at_sigterm_even_under_the_commands_signal_handling(tmp_path):
    with stop_requests():                # the handler every command runs under, inherited by a fork
        with pytest.raises(BrokenProcessPool):
            with FigureQueue(workers=2) as figures:
                figures.write(tmp_path, "slow", _slow_figure)
                workers = _until(lambda: list(figures._pool._processes.values()), 60, "the workers")
                for worker in workers:
                    worker.terminate()
                # Polled, not joined once: the pool's own thread reaps its workers too, and the thread
                # that waits second reads no exit code until the first has stored it.
                for worker in workers:
                    _until(lambda: worker.exitcode is not None, GONE_WITHIN_S, f"worker {worker.pid} to end")
                    assert worker.exitcode == -signal.SIGTERM
    assert not list(tmp_path.iterdir())


SUPERVISOR = """
import sys, time
from nnsmc.realtime.load import start_load
from nnsmc.realtime.rehearsal import ControllerProcess, RehearsalConfig

load = start_load([0])
controller = ControllerProcess(RehearsalConfig(controller="pd", scenario="ptp", realtime=False),
                               "127.0.0.1:0", None)
print(load[0].pid, controller.pid, flush=True)
time.sleep(120)
"""


def test_the_rehearsals_children_die_with_it(tmp_path):
    token, env = _marked_env(tmp_path)
    supervisor = subprocess.Popen([sys.executable, "-c", SUPERVISOR], env=env, stdout=subprocess.PIPE,
                                  start_new_session=True)
    try:
        children = [int(pid) for pid in supervisor.stdout.readline().split()]
        assert len(children) == 2 and all(_alive(pid) for pid in children)
        supervisor.kill()
        supervisor.wait(60)
        _until(lambda: not _marked(token), GONE_WITHIN_S, "the load and controller processes to end")
    finally:
        supervisor.kill()
        _kill_all(token)
