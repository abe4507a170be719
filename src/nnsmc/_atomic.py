"""Files written whole or not at all.

Every report, summary, table, record and figure nnsmc writes goes through `replacing`: the data goes
to a temporary file in the same folder, which is flushed to disk and renamed over the file only
once it is complete, so a full disk, a crash or a kill never leaves a cut-off file, and an earlier
complete one stays until the new one replaces it. An OSError (a full disk, say) names the file.
"""

from __future__ import annotations

import glob
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

SUFFIX = ".tmp"


@contextmanager
def replacing(path: str | Path, mode: str = "w") -> Iterator[IO]:
    """An open temporary file ("w": text in UTF-8, "wb": bytes) that becomes `path` when the block
    ends; removed on any error, and an OSError raised with `path` as its file name."""
    if mode not in ("w", "wb"):
        raise ValueError(f"mode must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    temporary = path.with_name(f".{path.name}.{os.getpid()}{SUFFIX}")
    try:
        with naming(path):
            fd = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_CLOEXEC, 0o666)
            with open(fd, mode, **({"encoding": "utf-8"} if mode == "w" else {})) as file:
                yield file
                file.flush()
                os.fsync(file.fileno())
            os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


@contextmanager
def naming(path: str | Path) -> Iterator[None]:
    """Raise an OSError of the block again with `path` as its file name (a full disk names the file
    it was writing)."""
    try:
        yield
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc


def write_file(path: str | Path, data: str | bytes) -> Path:
    """Write `data` (text in UTF-8, or bytes) to `path` through `replacing`; returns the path."""
    with replacing(path, "wb" if isinstance(data, bytes) else "w") as file:
        file.write(data)
    return Path(path)


def discard_partial(path: str | Path) -> None:
    """Remove what processes killed while writing `path` left of it (their temporary files)."""
    path = Path(path)
    for temporary in path.parent.glob(f".{glob.escape(path.name)}.*{SUFFIX}"):
        temporary.unlink(missing_ok=True)
