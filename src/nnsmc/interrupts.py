"""Stopping long work cleanly, however often it is asked to stop.

Inside `stop_requests()`, the first SIGINT (Ctrl-C) or SIGTERM raises KeyboardInterrupt in the main
thread, where the work stops its workers and writes what it has; every later one is ignored, until
the process has ended, so that a second Ctrl-C cannot cut that clean-up short (it is bounded in
time: `stop_workers`). Worker processes call `start_worker` first, and every other process nnsmc
starts `die_with_parent`, so that they end with the process that started them, even when it is
killed (SIGKILL) and cannot stop them itself.

While the main thread blocks on futures (wait_stoppable), a stop is held and raised between two
short waits rather than where the signal lands: a KeyboardInterrupt raised inside
threading.Condition.wait can leave its lock released, and the `with` around it then fails with
"release unlocked lock" instead of stopping.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_PR_SET_PDEATHSIG = 1
_LIBC = ctypes.CDLL(None, use_errno=True) if sys.platform.startswith("linux") else None   # loaded before any fork
TERMINATE_TIMEOUT_S = 3.0
STOP_POLL_S = 0.1       # a stop held during wait_stoppable is raised within this


class _Hold:
    """Whether a stop request is being held (active) and whether one came meanwhile (requested)."""

    active = False
    requested = False


_HOLD = _Hold()


@contextmanager
def stop_requests() -> Iterator[None]:
    """Turn the first SIGINT or SIGTERM into KeyboardInterrupt and ignore the ones after it."""
    if threading.current_thread() is not threading.main_thread():   # signals reach the main thread only
        yield
        return
    stopping = False

    def request_stop(signum, frame) -> None:
        nonlocal stopping
        if not stopping:
            stopping = True
            if _HOLD.active:
                _HOLD.requested = True
            else:
                raise KeyboardInterrupt

    previous = {s: signal.signal(s, request_stop) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for s, handler in previous.items():     # once stopping, stay deaf until the process has ended
            signal.signal(s, signal.SIG_IGN if stopping else handler)


@contextmanager
def _stops_held() -> Iterator[None]:
    """Inside, stop_requests holds a stop instead of raising it; leaving raises the held one."""
    _HOLD.active = True
    try:
        yield
    finally:
        _HOLD.active = False
        if _HOLD.requested:
            _HOLD.requested = False
            raise KeyboardInterrupt


def wait_stoppable(futures: set[Future], return_when: str = FIRST_COMPLETED) -> tuple[set[Future], set[Future]]:
    """concurrent.futures.wait(futures, return_when=...) without a timeout, in waits of STOP_POLL_S
    between which a stop request (stop_requests) is raised as KeyboardInterrupt, never inside one."""
    while True:
        with _stops_held():
            done, pending = wait(futures, timeout=STOP_POLL_S, return_when=return_when)
        if not pending or (return_when == FIRST_COMPLETED and done):
            return done, pending


@contextmanager
def signals_deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back while the block runs (they arrive after it). Processes started
    inside inherit the blocked signals, so that a Ctrl-C reaching the whole process group cannot
    interrupt a worker before start_worker has set it up."""
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def start_worker(parent_pid: int) -> None:
    """First thing in a worker process (started under signals_deferred): ignore SIGINT (the parent
    decides when to stop), end at SIGTERM (a forked worker would otherwise keep the parent's
    stop_requests handler, which ignores every SIGTERM after the first), let both through again, and
    die with the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
    die_with_parent(parent_pid)


def die_with_parent(parent_pid: int) -> None:
    """Be killed when the process `parent_pid`, which started this one, ends (Linux: PR_SET_PDEATHSIG;
    elsewhere a watcher thread); exit now if it already has. Also a subprocess's preexec_fn: on
    Linux the setting outlives exec."""
    if _LIBC is not None:
        _LIBC.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    else:
        threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()
    if os.getppid() != parent_pid:
        os._exit(1)


def stop_workers(pool: ProcessPoolExecutor) -> None:
    """End every process of `pool` now: SIGTERM, then SIGKILL for any still alive after
    TERMINATE_TIMEOUT_S; the pool is shut down without waiting for its work."""
    processes = list((pool._processes or {}).values())
    for process in processes:
        process.terminate()
    deadline = time.monotonic() + TERMINATE_TIMEOUT_S
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
        if process.is_alive():
            process.kill()
            process.join(1.0)
    pool.shutdown(wait=False, cancel_futures=True)


def _watch_parent(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        threading.Event().wait(1.0)
    os._exit(1)
