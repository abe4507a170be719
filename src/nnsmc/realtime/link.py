"""One end of the plant-controller exchange, whatever carries it (udp.py, shm.py).

A link sends the bytes of one message (protocol.py) and receives the next message until an absolute
deadline on the monotonic clock. The plant's end talks to one controller; the controller's end
answers whoever sent the last measurement.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

from ..errors import ConfigError

TRANSPORTS = ("udp", "shm")


class Link(ABC):
    """One end of a transport."""

    @property
    @abstractmethod
    def address(self) -> str:
        """What the other end needs to reach this one (host:port, or a shared-memory name)."""

    @abstractmethod
    def send(self, data: bytes) -> None:
        """Send one message (to the peer: the controller, or the sender of the last message received)."""

    @abstractmethod
    def receive(self, deadline_ns: int, wake_ns: int | None = None) -> bytes | None:
        """The next message, or None if none came before deadline_ns. wake_ns: no message is expected
        before then (a polling transport may sleep until it)."""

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
