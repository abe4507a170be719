"""Time as the rehearsal keeps it: the monotonic clock in integer nanoseconds and sleeps to an
absolute deadline on it (clock_nanosleep with TIMER_ABSTIME where libc has it), so that a late
wake-up never shifts the following periods; or, for a rehearsal that spins, busy waits to it."""

from __future__ import annotations

import ctypes
import ctypes.util
import time

from ..errors import ConfigError

CLOCK_MONOTONIC = 1
TIMER_ABSTIME = 1
now_ns = time.monotonic_ns


class Timespec(ctypes.Structure):
    """struct timespec: seconds and nanoseconds."""

    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


def _libc_nanosleep():
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        return libc.clock_nanosleep
    except (OSError, AttributeError):
        return None


_CLOCK_NANOSLEEP = _libc_nanosleep()


def sleep_until(deadline_ns: int) -> None:
    """Sleep until the monotonic clock reads deadline_ns (returns at once if it already has)."""
    if _CLOCK_NANOSLEEP is not None:
        spec = Timespec(deadline_ns // 1_000_000_000, deadline_ns % 1_000_000_000)
        while _CLOCK_NANOSLEEP(CLOCK_MONOTONIC, TIMER_ABSTIME, ctypes.byref(spec), None) != 0:
            pass                     # EINTR: a signal arrived; its handler has run, sleep on
        return
    remaining = deadline_ns - now_ns()
    if remaining > 0:
        time.sleep(remaining / 1e9)


def spin_until(deadline_ns: int) -> None:
    """Wait until the monotonic clock reads deadline_ns without sleeping: the CPU stays busy and never
    pays a wake-up (rehearsal --spin)."""
    while now_ns() < deadline_ns:
        pass


def period_ns(rate_hz: float) -> int:
    """The period of rate_hz in whole nanoseconds; ConfigError if the rate is not positive or its
    period is not a whole number of nanoseconds (the clock could not keep the controller's sample time)."""
    try:
        rate = float(rate_hz)
    except (TypeError, ValueError):
        raise ConfigError(f"the rate must be a number of Hz, got {rate_hz!r}") from None
    if not rate > 0 or rate == float("inf"):
        raise ConfigError(f"the rate must be a finite number of Hz > 0, got {rate_hz}")
    period = 1e9 / rate
    if abs(period - round(period)) > 1e-6 or round(period) < 1000:
        raise ConfigError(f"a rate of {rate:g} Hz has a period of {period:.3f} ns, not a whole number of "
                          f"nanoseconds of at least 1 us: the plant's clock could not match the controller's "
                          f"sample time 1/{rate:g} s")
    return int(round(period))
