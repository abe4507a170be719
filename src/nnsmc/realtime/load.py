"""Processes that keep CPUs busy during a rehearsal.

--load: one on each CPU the rehearsal does not use, so figures under load can be set beside figures
at rest; each streams through an array larger than the caches, so it competes for the memory bus and
the shared cache as well as for time.

--idle-poll: one on the rehearsal's own CPU at SCHED_IDLE, the lowest priority, which runs only when
the plant and controller both wait and yields the CPU the moment either wakes: the CPU never halts
between periods (what the kernel's idle=poll does for every CPU). A halted CPU is slow to wake on a
virtual machine, where a halt hands the CPU to the host; the spinner touches almost no memory.
"""

from __future__ import annotations

import multiprocessing
import os
from typing import Any

import numpy as np

from ..interrupts import die_with_parent

LOAD_BYTES = 32 * 2**20


def _burn(cpu: int, parent_pid: int) -> None:
    die_with_parent(parent_pid)
    try:
        os.sched_setaffinity(0, {cpu})
    except (AttributeError, OSError):
        pass
    work = np.ones(LOAD_BYTES // 8)
    while True:
        work *= 1.0000001
        work.sum()


def _spin(parent_pid: int) -> None:
    die_with_parent(parent_pid)
    while True:
        pass


def _start(target, args: tuple, name: str) -> multiprocessing.Process:
    """A daemon process running target(*args, this process's id); it dies with this process."""
    proc = multiprocessing.get_context("spawn").Process(target=target, args=(*args, os.getpid()), daemon=True,
                                                        name=name)
    proc.start()
    return proc


def start_load(cpus: list[int]) -> list[multiprocessing.Process]:
    """One busy process per CPU in `cpus`; stop them with stop_load."""
    return [_start(_burn, (cpu,), f"nnsmc-load-{cpu}") for cpu in cpus]


def start_idle_poll(cpu: int | None) -> tuple[list[multiprocessing.Process], dict[str, Any]]:
    """The SCHED_IDLE spinner pinned to `cpu` (stop it with stop_load), and the setting as granted or
    not (settings.py's form); no process if the system refuses the pinning or the policy."""
    if cpu is None or not hasattr(os, "SCHED_IDLE"):
        return [], {"granted": False, "detail": "no CPU affinity or SCHED_IDLE on this system"}
    proc = _start(_spin, (), f"nnsmc-idle-poll-{cpu}")
    try:
        os.sched_setaffinity(proc.pid, {cpu})
        os.sched_setscheduler(proc.pid, os.SCHED_IDLE, os.sched_param(0))
    except OSError as exc:
        stop_load([proc])
        return [], {"granted": False, "detail": str(exc)}
    return [proc], {"granted": True, "detail": f"a SCHED_IDLE spinner keeps CPU {cpu} from halting", "cpu": cpu}


def stop_load(procs: list[multiprocessing.Process]) -> None:
    """End the busy processes and wait for them."""
    for p in procs:
        p.terminate()
    for p in procs:
        p.join(timeout=5)
        if p.is_alive():
            p.kill()
            p.join()
