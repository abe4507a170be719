"""Output places, checked before any work starts.

- `claim_folder`: the folder of `run`, `reproduce`, `compare` and `demo` is new or empty, so that it
  never mixes the files of two runs; `force` clears an earlier output of this tool first (a folder
  holding the MARKER file it writes), never any other folder.
- `make_folder`: a folder (`rehearse --out`) exists or is created, and files can be written in it.
- `check_file`: a file (`bench --out`) can be created where it is asked for.
- `FolderLock`: one process at a time writes a sweep (or tuning) folder; a second one is refused
  with the holder's process id. The lock is the operating system's (flock), so it goes away with
  its holder, however that process ends; its file is removed when the holder releases it. A process
  forked while a lock is held (a figure worker) closes its copy of the lock's file at once: a copy
  would keep the lock held after the holder's death, in the name of a dead process.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import socket
import time
from pathlib import Path

from .._atomic import write_file
from ..errors import ConfigError

MARKER = ".nnsmc-output"
LOCK = ".nnsmc-lock"


def claim_folder(out: Path, *, force: bool = False) -> None:
    """Create `out` (new or empty), or with `force` empty an earlier output of this tool."""
    if out.is_dir() and any(out.iterdir()):
        if not force:
            raise ConfigError(f"--out {out} is not empty: choose a new folder, or pass --force to replace "
                              f"the earlier output in it")
        if not (out / MARKER).is_file():
            raise ConfigError(f"--out {out} is not empty and holds no output of nnsmc (no {MARKER} file); "
                              f"--force replaces only those: empty it yourself or choose another folder")
        for entry in out.iterdir():
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()
    make_folder(out)
    write_file(out / MARKER, "written by nnsmc; `--force` may replace this folder's contents\n")


def check_file(path: Path) -> None:
    """Raise ConfigError unless a file can be written at `path` (its folders are created)."""
    if path.is_dir():
        raise ConfigError(f"--out {path} is a folder; give a file name")
    make_folder(path.parent)
    existed = path.exists()
    try:
        with path.open("a"):
            pass
    except OSError as exc:
        raise ConfigError(f"cannot write --out {path}: {exc.strerror}") from None
    if not existed:
        path.unlink()


def make_folder(folder: Path) -> None:
    """Create `folder` (and its parents) unless it exists; ConfigError unless files can be written in it."""
    if folder.exists() and not folder.is_dir():
        raise ConfigError(f"cannot write into {folder}: it is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".nnsmc-probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise ConfigError(f"cannot write into {folder}: {exc.strerror}") from None


_HELD: dict[Path, FolderLock] = {}    # folders this process holds: taking one again inside is a no-op


def _close_inherited_locks() -> None:
    """In a child just forked: close the copies of the parent's lock files (closing, unlike
    unlocking, leaves the parent's lock held)."""
    for lock in _HELD.values():
        lock._file.close()
        lock._file = None
    _HELD.clear()


os.register_at_fork(after_in_child=_close_inherited_locks)


class FolderLock:
    """Hold `folder`'s lock while the block runs (the folder is created); ConfigError naming the
    holder if another process has it."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self._file = None

    def __enter__(self) -> FolderLock:
        if self.folder.resolve() in _HELD:
            return self
        make_folder(self.folder)
        path = self.folder / LOCK
        while True:
            handle = path.open("a+")
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.seek(0)
                holder = handle.read().strip() or "unknown"
                handle.close()
                raise ConfigError(f"{self.folder} is in use by another nnsmc process ({holder}); wait for it to "
                                  f"end or choose another --out") from None
            if path.exists() and os.stat(path).st_ino == os.fstat(handle.fileno()).st_ino:
                break
            handle.close()      # its holder removed the file as we opened it: lock the new one
        handle.seek(0)
        handle.truncate()
        handle.write(json.dumps({"pid": os.getpid(), "host": socket.gethostname(),
                                 "since": time.strftime("%Y-%m-%d %H:%M:%S")}) + "\n")
        handle.flush()
        self._file = handle
        _HELD[self.folder.resolve()] = self
        return self

    def __exit__(self, *exc_info) -> None:
        if self._file is not None:
            (self.folder / LOCK).unlink(missing_ok=True)     # while still holding it (see __enter__)
            self._file.close()
            self._file = None
            _HELD.pop(self.folder.resolve(), None)
