"""--load: busy processes on the CPUs the rehearsal does not use, so figures under load can be set
beside figures at rest. Each one streams through an array larger than the caches, so it competes for
the memory bus and the shared cache as well as for time."""

from __future__ import annotations

import multiprocessing
import os

import numpy as np

LOAD_BYTES = 32 * 2**20


def _burn(cpu: int) -> None:
    try:
        os.sched_setaffinity(0, {cpu})
    except (AttributeError, OSError):
        pass
    work = np.ones(LOAD_BYTES // 8)
    while True:
        work *= 1.0000001
        work.sum()


def start_load(cpus: list[int]) -> list[multiprocessing.Process]:
    """One busy process per CPU in `cpus`; stop them with stop_load."""
    context = multiprocessing.get_context("spawn")
    procs = [context.Process(target=_burn, args=(cpu,), daemon=True, name=f"nnsmc-load-{cpu}") for cpu in cpus]
    for p in procs:
        p.start()
    return procs


def stop_load(procs: list[multiprocessing.Process]) -> None:
    """End the busy processes and wait for them."""
    for p in procs:
        p.terminate()
    for p in procs:
        p.join(timeout=5)
        if p.is_alive():
            p.kill()
            p.join()
