"""UDP datagrams, one message each: the transport a robot driver on another machine can speak.

The controller binds a port (on the loopback address by default) and answers each measurement to the
address it came from; the plant binds any free port and sends to the controller.
"""

from __future__ import annotations

import errno
import socket

from ..errors import ConfigError
from .clock import now_ns
from .link import Link

MAX_DATAGRAM = 65507
LOOPBACK = "127.0.0.1"


def parse_address(text: str) -> tuple[str, int]:
    """"host:port" -> (host, port); ConfigError if it is not one."""
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ConfigError(f"expected HOST:PORT with a port 0-65535, got {text!r}")
    return host, int(port)


def _bound_socket(host: str, port: int) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        if exc.errno == errno.EADDRINUSE:
            raise ConfigError(f"UDP port {host}:{port} is busy (another process has bound it)") from None
        raise ConfigError(f"cannot bind UDP {host}:{port}: {exc.strerror}") from None
    return sock


class UdpLink(Link):
    """A UDP socket bound to (host, port); with `peer` it sends there and hears only it (the plant's
    end), without it answers the sender of the last message (the controller's end)."""

    def __init__(self, host: str = LOOPBACK, port: int = 0, *, peer: tuple[str, int] | None = None) -> None:
        self._sock = _bound_socket(host, port)
        self._peer = peer
        self._answers_sender = peer is None
        if peer is not None:
            self._sock.connect(peer)

    @property
    def address(self) -> str:
        host, port = self._sock.getsockname()
        return f"{host}:{port}"

    def send(self, data: bytes) -> None:
        if self._peer is None:
            return                      # nobody has spoken to this end yet
        try:
            self._sock.sendto(data, self._peer)
        except ConnectionRefusedError:
            pass                        # the other end is gone: it will show as missed periods

    def receive(self, deadline_ns: int, wake_ns: int | None = None) -> bytes | None:
        while True:
            remaining = deadline_ns - now_ns()
            self._sock.settimeout(max(remaining, 0) / 1e9)
            try:
                data, sender = self._sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, TimeoutError):
                return None
            except ConnectionRefusedError:  # an earlier datagram found no listener; wait on
                if remaining <= 0:
                    return None
                continue
            if self._answers_sender:
                self._peer = sender
            return data

    def close(self) -> None:
        self._sock.close()
