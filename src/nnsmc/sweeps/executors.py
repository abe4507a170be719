"""Where the runs of a sweep execute: a local pool of processes (default, one per core) or an
existing Dask distributed cluster. Both take the same pure function and the same runs and yield
each run's row as it finishes, in whatever order; the table is put in plan order afterwards.

Workers ignore Ctrl-C: the interrupt reaches the sweep's own process, which stops the workers and
keeps every row already written.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from ..errors import ConfigError, NnsmcError
from .runner import identity_row
from .spec import Run

RunFunction = Callable[[dict[str, Any], Run], dict[str, Any]]


class WorkerLost(NnsmcError):
    """A worker process died (killed, or crashed by a run); the runs it held did not finish."""


def _ignore_interrupt() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class LocalPool:
    """Processes on this machine, spawned on first use and kept until close(): each imports nnsmc and
    loads the compiled kernels once."""

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers if workers is not None else (os.cpu_count() or 1)
        if self.workers < 1:
            raise ConfigError(f"workers must be >= 1, got {self.workers}")
        self.description = f"local pool of {self.workers} process{'es' if self.workers > 1 else ''}"
        self._pool: ProcessPoolExecutor | None = None

    def results(self, fn: RunFunction, base: dict[str, Any], runs: Sequence[Run]) -> Iterator[dict[str, Any]]:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"),
                                             initializer=_ignore_interrupt)
        complete = False
        try:
            pending = {self._pool.submit(fn, base, run) for run in runs}
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    try:
                        yield future.result()
                    except BrokenProcessPool:
                        raise WorkerLost("a worker process died; the runs it held are missing "
                                         "(run the same command again to complete them)") from None
            complete = True
        finally:
            if not complete:   # interrupted, or a worker died: stop the others now
                self._terminate()

    def _terminate(self) -> None:
        processes = list((self._pool._processes or {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.terminate()
        self._pool = None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None


class DaskCluster:
    """An existing dask.distributed scheduler; its workers need nnsmc installed (the same version)."""

    def __init__(self, address: str, timeout_s: float = 5.0) -> None:
        from distributed import Client

        try:
            self.client = Client(address, timeout=f"{timeout_s}s", set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ConfigError(f"cannot reach the Dask scheduler at {address!r}: {exc}") from None
        self.description = f"Dask cluster at {address}"

    def results(self, fn: RunFunction, base: dict[str, Any], runs: Sequence[Run]) -> Iterator[dict[str, Any]]:
        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        futures = {self.client.submit(fn, base, run, pure=False): run for run in runs}
        try:
            for future in as_completed(futures, loop=self.client.loop):
                try:
                    yield future.result()
                except KilledWorker as exc:   # the run took its workers down: record it as failed
                    yield {**identity_row(base, futures[future]), "error": f"KilledWorker: {exc}", "wall_s": None}
        finally:
            self.client.cancel(list(futures))

    def close(self) -> None:
        self.client.close()
