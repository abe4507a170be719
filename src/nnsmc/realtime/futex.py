"""Blocking on a 32-bit word of shared memory until it changes: the Linux futex system call
(futex(2)), called through ctypes. A waiter sleeps in the kernel, its CPU free, until a writer that
changed the word wakes it, a signal arrives, or an absolute deadline on the monotonic clock passes;
the kernel compares the word with the value the waiter last saw before it sleeps, so a change made
between the waiter's last look and its sleep is never slept through."""

from __future__ import annotations

import ctypes
import platform
import sys

from ..errors import ConfigError
from .clock import Timespec

SYS_FUTEX = {"x86_64": 202}          # the system call's number per architecture (x86-64 only: shm.py)
FUTEX_WAKE = 1
FUTEX_WAIT_BITSET = 9                # the timeout is an absolute time on CLOCK_MONOTONIC
MATCH_ANY = 0xFFFF_FFFF
WAKE_ALL = 0x7FFF_FFFF


def _syscall():
    number = SYS_FUTEX.get(platform.machine()) if sys.platform.startswith("linux") else None
    if number is None:
        return None, None
    call = ctypes.CDLL(None).syscall
    call.restype = ctypes.c_long
    call.argtypes = (ctypes.c_long, ctypes.c_void_p, ctypes.c_int, ctypes.c_uint32, ctypes.POINTER(Timespec),
                     ctypes.c_void_p, ctypes.c_uint32)
    return call, number


_SYSCALL, _NUMBER = _syscall()


class Futex:
    """The 32-bit word at `address` (4-byte aligned, in memory other processes map too)."""

    def __init__(self, address: int) -> None:
        if _SYSCALL is None:
            raise ConfigError(f"the shm transport needs Linux futexes on x86-64, not {sys.platform} on "
                              f"{platform.machine()}; use the udp transport")
        self._address = ctypes.c_void_p(address)
        self._deadline = Timespec()

    def wait(self, value: int, deadline_ns: int) -> None:
        """Sleep while the word holds `value` (its low 32 bits), until woken, a signal or deadline_ns;
        the caller looks at the word again (any of these, or a word already changed, returns)."""
        self._deadline.tv_sec, self._deadline.tv_nsec = divmod(deadline_ns, 1_000_000_000)
        _SYSCALL(_NUMBER, self._address, FUTEX_WAIT_BITSET, value & MATCH_ANY, self._deadline, None, MATCH_ANY)

    def wake(self) -> None:
        """Wake every process waiting on the word (after changing it)."""
        _SYSCALL(_NUMBER, self._address, FUTEX_WAKE, WAKE_ALL, None, None, 0)
