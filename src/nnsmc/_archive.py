"""Reading an .npz archive within bounds: every member is judged by the archive's directory and its
.npy header (name, shape, dtype, size) before any of its data is inflated.

`np.load` inflates a member in full to read it, and a file of 1 MB can hold a deflated array of
1 GiB. Here the caller sees each member's declared shape and dtype first (`member`), checks them
against what it expects, and only then reads (`read`), within the memory available. A header must
declare exactly the bytes its zip entry holds; Python objects (pickles) are never read.
"""

from __future__ import annotations

import io
import json
import math
import struct
import zipfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.lib import format as npy

from ._validation import require_memory
from .errors import ConfigError

MAX_HEADER_BYTES = 10_000       # numpy's own limit on an .npy header
MAX_JSON_CHARS = 1_000_000      # a JSON member (a run's or a state's metadata takes about 1 kB)
_HEADER_READERS = {(1, 0): npy.read_array_header_1_0, (2, 0): npy.read_array_header_2_0}


@dataclass(frozen=True)
class Member:
    """What an .npy member declares: its shape and dtype."""

    shape: tuple[int, ...]
    dtype: np.dtype

    @property
    def nbytes(self) -> int:
        return math.prod(self.shape) * self.dtype.itemsize


class Archive:
    """An .npz file open for bounded reading (a context manager); every failure is a ConfigError
    naming the file as not a readable `kind`."""

    def __init__(self, path: Path, kind: str) -> None:
        self.path, self.kind = path, kind
        with self._reading():
            self._zip = zipfile.ZipFile(path)
        self._entries = {info.filename.removesuffix(".npy"): info for info in self._zip.infolist()
                         if info.filename.endswith(".npy")}
        self.names = frozenset(self._entries)
        self._members: dict[str, Member] = {}

    def __enter__(self) -> Archive:
        return self

    def __exit__(self, *exc: object) -> None:
        self._zip.close()

    def member(self, name: str) -> Member:
        """The shape and dtype member `name` declares, read from its header alone."""
        if name not in self._members:
            info = self._entries[name]
            with self._reading(), self._zip.open(info) as stream:
                header = _bounded_header(stream)
                buffer = io.BytesIO(header)
                version = npy.read_magic(buffer)
                if version not in _HEADER_READERS:
                    raise ValueError(f"member {name} is .npy version {version}, not 1.0 or 2.0")
                shape, _, dtype = _HEADER_READERS[version](buffer)
            found = Member(tuple(shape), dtype)
            if dtype.hasobject:
                raise ConfigError(f"{self.path}: array {name} holds Python objects, which nnsmc never loads")
            if info.file_size != len(header) + found.nbytes:
                raise ConfigError(f"{self.path} is not a readable {self.kind}: array {name} declares "
                                  f"{found.nbytes} bytes ({dtype} of shape {found.shape}) but its entry holds "
                                  f"{info.file_size - len(header)}")
            self._members[name] = found
        return self._members[name]

    def read(self, names: Iterable[str]) -> dict[str, np.ndarray]:
        """The arrays `names` (their headers checked by `member`), if they fit in the memory available."""
        names = list(names)
        require_memory(f"reading {self.path}", sum(self.member(name).nbytes for name in names))
        arrays = {}
        for name in names:
            with self._reading(), self._zip.open(self._entries[name]) as stream:
                arrays[name] = npy.read_array(stream, allow_pickle=False)
        return arrays

    def json(self, name: str, max_chars: int = MAX_JSON_CHARS) -> Any:
        """The JSON value in member `name`, a text scalar of at most max_chars characters."""
        member = self.member(name)
        if member.shape != () or member.dtype.kind != "U" or member.dtype.itemsize > 4 * max_chars:
            raise ConfigError(f"{self.path} is not a readable {self.kind}: {name} is not JSON text of at most "
                              f"{max_chars} characters (it is {member.dtype} of shape {member.shape})")
        text = str(self.read([name])[name])
        with self._reading():
            return json.loads(text)

    @contextmanager
    def _reading(self) -> Iterator[None]:
        try:
            yield
        except ConfigError:
            raise
        except Exception as exc:  # noqa: BLE001 - zipfile, zlib, json and NumPy raise many kinds on a damaged file
            raise ConfigError(f"{self.path} is not a readable {self.kind}: {type(exc).__name__}: {exc}") from None


def _bounded_header(stream: io.BufferedIOBase) -> bytes:
    """The magic string, version, length and header of an .npy stream, refused past MAX_HEADER_BYTES."""
    start = stream.read(12)
    if len(start) < 10:
        raise ValueError("an .npy header is cut short")
    size_bytes = 2 if start[6] == 1 else 4
    (length,) = struct.unpack("<H" if size_bytes == 2 else "<I", start[8:8 + size_bytes])
    if length > MAX_HEADER_BYTES:
        raise ValueError(f"an .npy header of {length} bytes (at most {MAX_HEADER_BYTES})")
    return start + stream.read(8 + size_bytes + length - len(start))
