"""What the native engines (MuJoCo, Pinocchio's URDF parser urdfdom) print, kept off the terminal and
out of the working directory: importing this module turns MuJoCo's log file (MUJOCO_LOG.TXT in the
working directory) off, and `captured` catches what a call writes on the C-level stdout and stderr
(file descriptors 1 and 2), so that it becomes part of the one-line error or warning reporting it.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
import tempfile
import threading
from collections.abc import Iterator

import mujoco

BRIEF_CHARS = 300

_log = mujoco.MjLogConfig.get()
_log.logto_file = False        # MuJoCo's default log handler still prints its warnings to stderr
_log.set()
_libc = ctypes.CDLL(None)
_one_at_a_time = threading.RLock()     # the descriptors are the process's: threads take turns


class Printed:
    """The text written while a `captured` block ran (whitespace runs as one space); set on exit."""

    text = ""

    def brief(self) -> str:
        """The text shortened to BRIEF_CHARS characters."""
        return self.text if len(self.text) <= BRIEF_CHARS else self.text[:BRIEF_CHARS - 3] + "..."


def _flush() -> None:
    sys.stdout.flush()
    sys.stderr.flush()
    _libc.fflush(None)


@contextlib.contextmanager
def captured() -> Iterator[Printed]:
    """File descriptors 1 and 2 into a temporary file while the block runs (Python's and C's
    buffered streams flushed on both sides; one thread at a time); the yielded Printed holds what was
    written once the block ends."""
    printed = Printed()
    with _one_at_a_time, tempfile.TemporaryFile() as sink:
        _flush()
        saved = [os.dup(1), os.dup(2)]
        try:
            os.dup2(sink.fileno(), 1)
            os.dup2(sink.fileno(), 2)
            yield printed
        finally:
            _flush()
            for fd, copy in zip((1, 2), saved):
                os.dup2(copy, fd)
                os.close(copy)
            sink.seek(0)
            printed.text = " ".join(sink.read().decode("utf-8", "replace").split())
