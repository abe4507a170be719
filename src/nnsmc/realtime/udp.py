"""UDP datagrams, one message each: the transport a robot driver on another machine can speak.

The controller binds a port (on the loopback address by default) and answers each measurement to the
address it came from; the plant binds any free port and sends to the controller. The controller's end
takes the newest datagram waiting: one that fell behind skips the measurements queued before it, as a
shared-memory reader finds the slot overwritten (their answers would come too late to be used). A
receiving end waits in select(2), whose timeout has microsecond resolution (a socket timeout's poll(2)
rounds up to whole milliseconds, past a 1 kHz plant's torque deadline), then takes the datagram
without blocking; a spinning end (spin=True) tries the non-blocking receive again and again instead.
"""

from __future__ import annotations

import errno
import select
import socket

import numpy as np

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

    capacity = MAX_DATAGRAM

    def __init__(self, host: str = LOOPBACK, port: int = 0, *, peer: tuple[str, int] | None = None,
                 spin: bool = False) -> None:
        self.spin = spin
        self._sock = _bound_socket(host, port)
        self._sock.setblocking(False)
        self._readable = [self._sock]
        self._peer = peer
        self._answers_sender = peer is None
        if peer is not None:
            self._sock.connect(peer)

    @property
    def address(self) -> str:
        host, port = self._sock.getsockname()
        return f"{host}:{port}"

    def send(self, data: bytes | memoryview) -> None:
        if self._peer is None:
            return                      # nobody has spoken to this end yet
        try:
            if self._answers_sender:
                self._sock.sendto(data, self._peer)
            else:
                self._sock.send(data)   # connected to the peer
        except (ConnectionRefusedError, BlockingIOError):
            pass                        # the other end is gone, or its queue is full: missed periods show it

    def receive_into(self, buf: np.ndarray, deadline_ns: int) -> int:
        while True:
            if not self.spin and not select.select(self._readable, (), (), max(deadline_ns - now_ns(), 0) / 1e9)[0]:
                return 0
            try:
                if self._answers_sender:
                    nbytes, self._peer = self._sock.recvfrom_into(buf)
                    return self._newest(buf, nbytes)
                return self._sock.recv_into(buf)
            except (BlockingIOError, ConnectionRefusedError):
                # nothing (yet, or after all), or an earlier datagram found no listener
                if self.spin and now_ns() >= deadline_ns:
                    return 0

    def _newest(self, buf: np.ndarray, nbytes: int) -> int:
        """The length of the last datagram queued behind the one just received into buf, which each
        replaces in buf in turn (nbytes if none is)."""
        while True:
            try:
                nbytes, self._peer = self._sock.recvfrom_into(buf)
            except (BlockingIOError, ConnectionRefusedError):
                return nbytes

    def close(self) -> None:
        self._sock.close()
