"""Where the runs of a sweep execute: a local pool of processes (default, one per core) or an
existing Dask distributed cluster. Both take the same pure function and the same runs and yield
each run's row as it finishes, in whatever order; the table is put in plan order afterwards.

Workers ignore Ctrl-C: the interrupt reaches the sweep's own process, which stops the workers (within
interrupts.TERMINATE_TIMEOUT_S) and keeps every row already written. Workers die with that process,
even when it is killed (interrupts.start_worker); its temporary folder, left behind then, is removed
by the next pool.
"""

from __future__ import annotations

import asyncio
import multiprocessing
import os
import re
import shutil
import tempfile
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from ..._extras import require
from ..._validation import require_memory
from ...errors import ConfigError
from ...interrupts import signals_deferred, start_worker, stop_workers, wait_stoppable
from .runner import identity_row
from .spec import Run

RunFunction = Callable[[dict[str, Any], Run], dict[str, Any]]


WORKER_DIED = "the worker process died while running this run, alone"
MAX_WORKERS_PER_CORE = 4
TEMP_PREFIX = "nnsmc-pool-"
WORKER_BYTES = 250e6     # a worker with nnsmc, NumPy, MuJoCo and the compiled kernels loaded: about 200 MB


def _tracked(fn: RunFunction, base: dict[str, Any], run: Run, marks: str) -> dict[str, Any]:
    """fn in a worker, with a mark of the run left in `marks` while it executes (read after a crash)."""
    mark = Path(marks) / str(os.getpid())
    mark.write_text(str(run.index))
    row = fn(base, run)
    mark.unlink()
    return row


class LocalPool:
    """Processes on this machine, spawned on first use and kept until close(): each imports nnsmc and
    loads the compiled kernels once.

    When a worker dies (killed, or crashed by a run), the runs it was executing are run again, each
    alone in a fresh pool, and the others go on in a fresh pool: a run that kills its worker even
    alone becomes a failed row, any other run its row.
    """

    def __init__(self, workers: int | None = None) -> None:
        cores = os.cpu_count() or 1
        self.workers = workers if workers is not None else cores
        if not 1 <= self.workers <= MAX_WORKERS_PER_CORE * cores:
            raise ConfigError(f"workers must be between 1 and {MAX_WORKERS_PER_CORE} per core "
                              f"({MAX_WORKERS_PER_CORE * cores} here), got {self.workers}")
        require_memory(f"a pool of {self.workers} worker processes", self.workers * WORKER_BYTES)
        self.description = f"local pool of {self.workers} process{'es' if self.workers > 1 else ''}"
        self._pool: ProcessPoolExecutor | None = None
        self._marks: str | None = None

    def results(self, fn: RunFunction, base: dict[str, Any], runs: Sequence[Run]) -> Iterator[dict[str, Any]]:
        complete = False
        try:
            todo = list(runs)
            while todo:
                broken = yield from self._until_broken(fn, base, todo)
                if broken is None:
                    break
                todo, suspects = broken
                for run in [r for r in todo if r.index in suspects]:
                    if (yield from self._until_broken(fn, base, [run])) is not None:
                        yield {**identity_row(base, run), "error": WORKER_DIED, "wall_s": None}
                todo = [r for r in todo if r.index not in suspects]
            complete = True
        finally:
            if not complete:   # interrupted: stop the workers now
                self._terminate()

    def _until_broken(self, fn: RunFunction, base: dict[str, Any], runs: Sequence[Run]):
        """Yield the rows of `runs`; return None when all finished, or (the runs not finished, the
        indices of those in flight) when a worker died."""
        if self._pool is None:
            self._pool = ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"),
                                             initializer=start_worker, initargs=(os.getpid(),))
        if self._marks is None:
            remove_stale_folders()
            self._marks = tempfile.mkdtemp(prefix=f"{TEMP_PREFIX}{os.getpid()}-")
        with signals_deferred():     # workers start here, on demand
            futures = {self._pool.submit(_tracked, fn, base, run, self._marks): run for run in runs}
        left = {run.index: run for run in runs}
        pending = set(futures)
        while pending:
            done, pending = wait_stoppable(pending)
            broken = False
            for future in done:
                try:
                    row = future.result()
                except BrokenProcessPool:
                    broken = True
                    continue
                del left[futures[future].index]
                yield row
            if broken:
                self._terminate()
                return list(left.values()), self._take_marks()
        return None

    def _take_marks(self) -> set[int]:
        suspects = set()
        for mark in Path(self._marks).iterdir():
            text = mark.read_text()
            if text.isdigit():
                suspects.add(int(text))
            mark.unlink()
        return suspects

    def _terminate(self) -> None:
        """Stop every worker now (interrupts.stop_workers)."""
        if self._pool is not None:
            stop_workers(self._pool)
            self._pool = None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
        if self._marks is not None:
            shutil.rmtree(self._marks, ignore_errors=True)
            self._marks = None


def remove_stale_folders() -> None:
    """Remove the temporary folders of pools whose process no longer runs (killed before closing)."""
    for folder in Path(tempfile.gettempdir()).glob(f"{TEMP_PREFIX}*-*"):
        pid = folder.name[len(TEMP_PREFIX):].split("-")[0]
        if pid.isdigit() and not _running(int(pid)):
            shutil.rmtree(folder, ignore_errors=True)


def _running(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:     # another user's process
        return True
    return True


class DaskCluster:
    """An existing dask.distributed scheduler, by its address (connected here, closed by close()) or
    as the caller's own `distributed.Client` (left open); its workers need nnsmc installed (the same
    version).

    An address is checked first (tcp:// or tls://, HOST:PORT), then a Dask handshake with the
    scheduler must complete within timeout_s, so that a wrong address, a closed port, or something
    that accepts the connection and never answers all end in one error line within that time.
    """

    def __init__(self, scheduler: Any, timeout_s: float = 5.0) -> None:
        require("distributed", "sweeps", "a Dask cluster")
        from distributed import Client

        self._owned = isinstance(scheduler, str)
        if not self._owned:
            if not isinstance(scheduler, Client):
                raise ConfigError(f"expected a scheduler address or a distributed.Client, got {scheduler!r}")
            self.client = scheduler
            self.description = f"Dask cluster at {scheduler.scheduler.address}"
            return
        check_scheduler_address(scheduler)
        try:
            asyncio.run(asyncio.wait_for(_handshake(scheduler, timeout_s), timeout_s))
        except (OSError, TimeoutError, ValueError) as exc:
            reason = str(exc) or f"no answer within {timeout_s:g} s"
            raise ConfigError(f"cannot reach the Dask scheduler at {scheduler!r}: {reason}") from None
        try:
            self.client = Client(scheduler, timeout=f"{timeout_s}s", set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ConfigError(f"cannot reach the Dask scheduler at {scheduler!r}: {exc}") from None
        self.description = f"Dask cluster at {scheduler}"

    def results(self, fn: RunFunction, base: dict[str, Any], runs: Sequence[Run]) -> Iterator[dict[str, Any]]:
        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        runs = list(runs)
        futures = dict(zip(self.client.map(fn, [base] * len(runs), runs, pure=False), runs))  # one message
        try:
            finished = as_completed(futures, loop=self.client.loop, with_results=True, raise_errors=False)
            for future, result in finished:
                if future.status != "error":
                    yield result
                    continue
                error = future.exception()
                if not isinstance(error, KilledWorker):
                    raise error
                # the run took its workers down: record it as failed
                yield {**identity_row(base, futures[future]), "error": f"KilledWorker: {error}", "wall_s": None}
        finally:
            self.client.cancel(list(futures))

    def close(self) -> None:
        if self._owned:
            self.client.close()


SCHEDULER_ADDRESS = re.compile(r"(?:(?:tcp|tls)://)?(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9][A-Za-z0-9.-]*):([0-9]{1,5})")


def check_scheduler_address(address: str) -> None:
    """Raise ConfigError unless `address` reads tcp://HOST:PORT (or tls://, or HOST:PORT)."""
    match = SCHEDULER_ADDRESS.fullmatch(address)
    if match is None or not 1 <= int(match[1]) <= 65535:
        raise ConfigError(f"--scheduler {address!r} is not a scheduler address: expected tcp://HOST:PORT "
                          f"with PORT in 1-65535")


async def _handshake(address: str, timeout_s: float) -> None:
    """Open a Dask connection to `address` (which exchanges a handshake) and close it."""
    from distributed.comm import connect

    comm = await connect(address, timeout=timeout_s)
    await comm.close()
