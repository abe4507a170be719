"""What a lab tunes for a real-time loop, asked for where the system allows and reported either way:
CPU pinning, SCHED_FIFO, locked memory, a fine timer slack, garbage collection frozen in the loop.
A run works when none is granted."""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

MCL_CURRENT, MCL_FUTURE = 1, 2
PR_SET_TIMERSLACK = 29
FIFO_PRIORITY = 50
SETTINGS = ("cpu_affinity", "sched_fifo", "memory_locked", "timer_slack", "gc_frozen")


def _libc():
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
    except OSError:
        return None


def realtime_cpu() -> int | None:
    """The CPU the rehearsal's two processes share (the highest one this process may use), or None."""
    try:
        return max(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return None


def other_cpus(cpu: int | None) -> list[int]:
    """The CPUs left for --load: every allowed CPU but `cpu` (all of them if that is the only one)."""
    try:
        cpus = sorted(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return [0]
    rest = [c for c in cpus if c != cpu]
    return rest or cpus


def _outcome(granted: bool, detail: str, **extra: Any) -> dict[str, Any]:
    return {"granted": granted, "detail": detail, **extra}


def spare_cpu(cpu: int | None) -> int | None:
    """Another CPU than `cpu` this process may use (the highest), for the controller of a rehearsal
    that spins; None if there is none."""
    rest = [c for c in other_cpus(cpu) if c != cpu]
    return rest[-1] if rest else None


def _rt_throttle() -> str:
    """The kernel's budget for real-time processes, as a clause for a report ("" where unreadable)."""
    try:
        runtime = Path("/proc/sys/kernel/sched_rt_runtime_us").read_text().strip()
        period = Path("/proc/sys/kernel/sched_rt_period_us").read_text().strip()
        return f" (sched_rt_runtime_us {runtime} of {period} here)"
    except OSError:
        return ""


def request(cpu: int | None, *, enabled: bool = True, fifo: bool = True) -> dict[str, dict[str, Any]]:
    """Ask for each setting for this process; returns {setting: {"granted", "detail", ...}}.
    fifo=False: SCHED_FIFO is not asked (a rehearsal that spins: the kernel throttles a real-time
    process that never sleeps, which would stall it for tens of milliseconds each second)."""
    if not enabled:
        off = _outcome(False, "not asked (--no-rt)")
        return {k: dict(off) for k in SETTINGS}
    libc = _libc()
    out: dict[str, dict[str, Any]] = {}
    try:
        if cpu is None:
            raise OSError("no CPU affinity on this system")
        os.sched_setaffinity(0, {cpu})
        out["cpu_affinity"] = _outcome(True, f"pinned to CPU {cpu}", cpu=cpu)
    except (AttributeError, OSError) as exc:
        out["cpu_affinity"] = _outcome(False, str(exc))
    try:
        if not fifo:
            raise OSError("not asked with --spin: the kernel throttles a SCHED_FIFO process that never sleeps"
                          + _rt_throttle())
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(FIFO_PRIORITY))
        out["sched_fifo"] = _outcome(True, f"SCHED_FIFO priority {FIFO_PRIORITY}", priority=FIFO_PRIORITY)
    except (AttributeError, OSError) as exc:
        out["sched_fifo"] = _outcome(False, str(exc))
    out["memory_locked"] = _libc_call(libc, "mlockall", MCL_CURRENT | MCL_FUTURE, ok="all pages locked")
    out["timer_slack"] = _libc_call(libc, "prctl", PR_SET_TIMERSLACK, 1, 0, 0, 0, ok="timer slack 1 ns")
    out["gc_frozen"] = _outcome(True, "garbage collection frozen and off in the loop")
    return out


def _libc_call(libc, name: str, *args: int, ok: str) -> dict[str, Any]:
    if libc is None or not hasattr(libc, name):
        return _outcome(False, f"{name} is not available")
    if getattr(libc, name)(*args) != 0:
        return _outcome(False, os.strerror(ctypes.get_errno()))
    return _outcome(True, ok)


def release(granted: dict[str, dict[str, Any]]) -> None:
    """Undo what `request` obtained (for a process that goes on after its loop)."""
    if granted.get("sched_fifo", {}).get("granted"):
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    if granted.get("memory_locked", {}).get("granted"):
        libc = _libc()
        if libc is not None:
            libc.munlockall()
    if granted.get("cpu_affinity", {}).get("granted"):
        try:
            os.sched_setaffinity(0, _ALL_CPUS)
        except OSError:
            pass


_ALL_CPUS = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else set()


@contextmanager
def gc_frozen(enabled: bool = True) -> Iterator[None]:
    """No garbage collection inside the block: what exists is frozen, the collector is off."""
    if not enabled:
        yield
        return
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.enable()
        gc.unfreeze()
