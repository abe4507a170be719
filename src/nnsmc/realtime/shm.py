"""Shared memory: a lock-free, sequence-numbered slot pair in one POSIX segment (same machine only).

Layout (little-endian): a 16-byte header (magic b"NSMCSHM2", uint32 capacity, uint32 the creator's process id), then
two slots, slot 0 written by the plant and slot 1 by the controller. A slot is
[uint64 begin][uint64 length][capacity bytes][uint64 end]. The writer of message number c stores
begin = c, then the bytes and their length, then end = c, then wakes the futex on the low 32 bits of
end (futex.py); a reader takes end, copies the bytes, then reads begin: the copy is whole if begin
equals end, and new if end differs from the last one it read. With nothing new, the reader waits on
that futex for the value it last read, so it sleeps in the kernel (its CPU free) until the writer's
wake-up or its deadline; a spinning end (spin=True) reads again at once instead. Each counter is one
aligned 8-byte store, and x86-64 keeps stores in order, so no lock is needed.
"""

from __future__ import annotations

import os
import struct
from multiprocessing import resource_tracker, shared_memory

import numpy as np

from ..errors import ConfigError
from .clock import now_ns
from .futex import Futex
from .link import Link

MAGIC = b"NSMCSHM2"         # 2: writers wake the reader's futex (version 1 readers polled)
HEADER = struct.Struct("<8sII")


def _slot_bytes(capacity: int) -> int:
    return 24 + (capacity + 7) // 8 * 8


class _Slot:
    """Views of one slot of the segment, and the futex on its end counter."""

    def __init__(self, buf: memoryview, offset: int, capacity: int) -> None:
        words = np.frombuffer(buf, dtype="<u8", count=2, offset=offset)
        self.begin, self.length = words[0:1], words[1:2]
        self.data = np.frombuffer(buf, dtype=np.uint8, count=capacity, offset=offset + 16)
        self.end = np.frombuffer(buf, dtype="<u8", count=1, offset=offset + _slot_bytes(capacity) - 8)
        self.futex = Futex(self.end.ctypes.data)      # little-endian: the low 32 bits come first


class ShmLink(Link):
    """One end of the slot pair. The plant's end creates the segment (`capacity`: the largest message
    in bytes) and removes it on close; the controller's end attaches to it by name."""

    def __init__(self, name: str | None = None, *, capacity: int | None = None, spin: bool = False) -> None:
        self.spin = spin
        self._owner = capacity is not None
        if self._owner:
            size = HEADER.size + 2 * _slot_bytes(capacity)
            self._shm = shared_memory.SharedMemory(name=name, create=True, size=size)
            self._shm.buf[:size] = bytes(size)
            HEADER.pack_into(self._shm.buf, 0, MAGIC, capacity, os.getpid())
        else:
            self._shm = _attach(name)
            magic, capacity, creator = HEADER.unpack_from(self._shm.buf)
            if magic != MAGIC:
                self._shm.close()
                raise ConfigError(f"shared-memory segment {name!r} is not an nnsmc slot pair")
            if creator != os.getpid():
                # Python < 3.13 hands an attached segment to this process's resource tracker, which
                # would remove it when this process ends: the creator owns it
                resource_tracker.unregister(self._shm._name, "shared_memory")  # noqa: SLF001
        self.capacity = capacity
        slots = [_Slot(self._shm.buf, HEADER.size + i * _slot_bytes(capacity), capacity) for i in (0, 1)]
        self._tx, self._rx = (slots[0], slots[1]) if self._owner else (slots[1], slots[0])
        self._sent = int(self._tx.end[0])
        self._seen = int(self._rx.end[0])

    @property
    def address(self) -> str:
        return self._shm.name

    def send(self, data: bytes | memoryview) -> None:
        nbytes = len(data)
        if nbytes > self.capacity:
            raise ConfigError(f"a {nbytes}-byte message does not fit the {self.capacity}-byte slot")
        tx = self._tx
        self._sent += 1
        tx.begin[0] = self._sent
        tx.data[:nbytes] = np.frombuffer(data, dtype=np.uint8)
        tx.length[0] = nbytes
        tx.end[0] = self._sent
        tx.futex.wake()

    def receive_into(self, buf: np.ndarray, deadline_ns: int) -> int:
        rx = self._rx
        while True:
            end = int(rx.end[0])
            if end != self._seen:
                nbytes = int(rx.length[0])
                buf[:nbytes] = rx.data[:nbytes]
                if int(rx.begin[0]) == end:
                    self._seen = end
                    return nbytes
                os.sched_yield()         # torn: the writer is at its next message; let it finish
            elif now_ns() >= deadline_ns:
                return 0
            elif not self.spin:
                rx.futex.wait(end, deadline_ns)

    def close(self) -> None:
        self._tx = self._rx = None       # drop the views before the buffer is released
        self._shm.close()
        if self._owner:
            self._shm.unlink()


def _attach(name: str | None) -> shared_memory.SharedMemory:
    try:
        return shared_memory.SharedMemory(name=name, create=False)
    except FileNotFoundError:
        raise ConfigError(f"no shared-memory segment named {name!r}") from None
