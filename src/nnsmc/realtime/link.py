"""One end of the plant-controller exchange, whatever carries it (udp.py, shm.py).

A link sends the bytes of one message (protocol.py) and receives the next message into a buffer the
caller keeps (protocol.Frame), blocking until it comes or an absolute deadline on the monotonic
clock passes; a waiting end leaves its CPU free, or, made with spin=True, busy-polls (rehearsal
--spin: no wake-up to pay, the CPU taken). The plant's end talks to one controller; the controller's
end answers whoever sent the last measurement.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ..errors import ConfigError

TRANSPORTS = ("udp", "shm")


class Link(ABC):
    """One end of a transport."""

    capacity: int        # the largest message it carries, bytes
    spin: bool = False   # a receiving end polls until the message or the deadline instead of sleeping

    @property
    @abstractmethod
    def address(self) -> str:
        """What the other end needs to reach this one (host:port, or a shared-memory name)."""

    @abstractmethod
    def send(self, data: bytes | memoryview) -> None:
        """Send one message (to the peer: the controller, or the sender of the last message received)."""

    @abstractmethod
    def receive_into(self, buf: np.ndarray, deadline_ns: int) -> int:
        """Receive the next message into buf (uint8, at least `capacity` bytes); its length in bytes,
        or 0 if none came before deadline_ns."""

    def receive(self, deadline_ns: int) -> bytes | None:
        """The next message as bytes, or None if none came before deadline_ns (receive_into, copied)."""
        buf = np.empty(self.capacity, dtype=np.uint8)
        nbytes = self.receive_into(buf, deadline_ns)
        return buf[:nbytes].tobytes() if nbytes else None

    @abstractmethod
    def close(self) -> None:
        """Release the socket or segment."""

    def __enter__(self) -> Link:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def check_transport(name: str) -> str:
    """`name` if it is a known transport, else ConfigError listing them."""
    if name not in TRANSPORTS:
        raise ConfigError(f"unknown transport {name!r}; known: {list(TRANSPORTS)}")
    return name
