"""Stopping long work cleanly, however often it is asked to stop.

Inside `stop_requests()`, the first SIGINT (Ctrl-C) or SIGTERM raises KeyboardInterrupt in the main
thread, where the work stops its workers and writes what it has; every later one is ignored, until
the process has ended, so that a second Ctrl-C cannot cut that clean-up short (it is bounded in
time: executors.LocalPool). Worker
processes call `die_with_parent` first, so that they end with the process that started them, even
when it is killed (SIGKILL) and cannot stop them itself.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_PR_SET_PDEATHSIG = 1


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
            raise KeyboardInterrupt

    previous = {s: signal.signal(s, request_stop) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for s, handler in previous.items():     # once stopping, stay deaf until the process has ended
            signal.signal(s, signal.SIG_IGN if stopping else handler)


@contextmanager
def signals_deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back while the block runs (they arrive after it). Processes started
    inside inherit the blocked signals, so that a Ctrl-C reaching the whole process group cannot
    interrupt a worker before die_with_parent has set it up."""
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def die_with_parent(parent_pid: int) -> None:
    """In a worker (started under signals_deferred): ignore SIGINT (the parent decides when to stop),
    let SIGTERM through again, and be killed when the parent process ends (Linux: PR_SET_PDEATHSIG;
    elsewhere a watcher thread); exit now if it already has."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    else:
        threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()
    if os.getppid() != parent_pid:
        os._exit(1)


def _watch_parent(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        threading.Event().wait(1.0)
    os._exit(1)
