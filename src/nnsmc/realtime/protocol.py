"""The rehearsal's message format (docs/REALTIME.md): what a plant, or a real robot driver, and the
controller process say to each other each period.

Every message is a 48-byte little-endian header followed by float64 arrays of `n_joints` values:

    offset size field
    0      4    magic b"NSMC"
    4      1    version (1)
    5      1    kind: 1 measurement (plant -> controller), 2 torque (controller -> plant), 3 stop (either way)
    6      2    n_joints (uint16)
    8      8    seq (uint64): the period's number; a torque echoes the measurement's
    16     8    t0_ns (int64): measurement: when the plant sampled; torque: when the controller received
    24     8    t1_ns (int64): measurement: when the plant sent; torque: when the controller sent
    32     8    period_ns (int64): the sender's nominal period (plant) or sample time (controller)
    40     4    code (int32): 0, or a stop's reason (STOP_*)
    44     4    reserved, zero

A measurement then carries q, qd (the velocity estimate), q_ref, qd_ref, qdd_ref (5 n values), a torque
carries tau (n values, N m), a stop nothing. Timestamps are each sender's own monotonic clock, in ns.

encode / decode turn messages into bytes and back; a Frame does the same in one buffer kept for the
whole run (the loops' path: a period allocates nothing and copies each value once).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from ..errors import NnsmcError

MAGIC = b"NSMC"
VERSION = 1
KIND_MEASUREMENT, KIND_TORQUE, KIND_STOP = 1, 2, 3
STOP_ENDED = 0          # the plant's run is over
STOP_INTERRUPTED = 1    # a signal (SIGINT, SIGTERM) ended the sender
STOP_REFUSED = 2        # the controller refuses the plant: period or joint count does not match
HEADER = struct.Struct("<4sBBHQqqqi4x")
MEASUREMENT_FIELDS = ("q", "qd", "q_ref", "qd_ref", "qdd_ref")


class ProtocolError(NnsmcError):
    """A datagram or slot that is not a message of this format."""


@dataclass
class Measurement:
    """What the plant sends at period `seq`: measured q and velocity estimate qd, and the reference."""

    seq: int
    t_sample_ns: int
    t_sent_ns: int
    period_ns: int
    q: np.ndarray
    qd: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    qdd_ref: np.ndarray

    @property
    def n_joints(self) -> int:
        return len(self.q)


@dataclass
class Torque:
    """The controller's answer to measurement `seq`: the torque command tau (N m)."""

    seq: int
    t_received_ns: int
    t_sent_ns: int
    period_ns: int
    tau: np.ndarray

    @property
    def n_joints(self) -> int:
        return len(self.tau)


@dataclass
class Stop:
    """The sender ends the exchange, with a reason (STOP_*), its joint count and its period."""

    code: int
    n_joints: int
    period_ns: int
    seq: int = 0


Message = Measurement | Torque | Stop


_VALUES = {KIND_MEASUREMENT: 5, KIND_TORQUE: 1, KIND_STOP: 0}      # float64 values per joint


def size(kind: int, n_joints: int) -> int:
    """Bytes of a message of this kind for n_joints."""
    return HEADER.size + 8 * _VALUES[kind] * n_joints


def encode(message: Message) -> bytes:
    """The message as bytes."""
    if isinstance(message, Measurement):
        head = HEADER.pack(MAGIC, VERSION, KIND_MEASUREMENT, message.n_joints, message.seq, message.t_sample_ns,
                           message.t_sent_ns, message.period_ns, 0)
        body = np.concatenate([np.asarray(getattr(message, f), dtype="<f8") for f in MEASUREMENT_FIELDS])
        return head + body.tobytes()
    if isinstance(message, Torque):
        head = HEADER.pack(MAGIC, VERSION, KIND_TORQUE, message.n_joints, message.seq, message.t_received_ns,
                           message.t_sent_ns, message.period_ns, 0)
        return head + np.asarray(message.tau, dtype="<f8").tobytes()
    return HEADER.pack(MAGIC, VERSION, KIND_STOP, message.n_joints, message.seq, 0, 0, message.period_ns,
                       message.code)


def header(data: bytes | bytearray | memoryview | np.ndarray, nbytes: int | None = None) -> \
        tuple[int, int, int, int, int, int, int]:
    """(kind, n_joints, seq, t0_ns, t1_ns, period_ns, code) of the message in the first nbytes of data
    (default: all of it); ProtocolError if those bytes are not one message."""
    nbytes = len(data) if nbytes is None else nbytes
    if nbytes < HEADER.size:
        raise ProtocolError(f"a message has at least {HEADER.size} bytes, got {nbytes}")
    magic, version, kind, n, seq, t0, t1, period, code = HEADER.unpack_from(data)
    if magic != MAGIC or version != VERSION:
        raise ProtocolError(f"not an nnsmc message (magic {magic!r}, version {version})")
    if kind not in _VALUES:
        raise ProtocolError(f"unknown message kind {kind}")
    if nbytes != size(kind, n):
        raise ProtocolError(f"a kind-{kind} message for {n} joints has {size(kind, n)} bytes, got {nbytes}")
    return kind, n, seq, t0, t1, period, code


def decode(data: bytes | bytearray | memoryview) -> Message:
    """The message in `data`; ProtocolError if it is not one."""
    kind, n, seq, t0, t1, period, code = header(data)
    if kind == KIND_STOP:
        return Stop(code, n, period, seq)
    values = np.frombuffer(data, dtype="<f8", offset=HEADER.size).astype(np.float64)
    if kind == KIND_TORQUE:
        return Torque(seq, t0, t1, period, values)
    q, qd, q_ref, qd_ref, qdd_ref = values.reshape(5, n)
    return Measurement(seq, t0, t1, period, q, qd, q_ref, qd_ref, qdd_ref)


class Frame:
    """One buffer for the messages of an n-joint exchange, reused every period.

    `buf` (capacity bytes, at least a measurement's) is what a link receives into and sends from; the
    arrays q, qd, q_ref, qd_ref, qdd_ref (a measurement's) and tau (a torque's) are views of its value
    area: write them, then pack() the header; or receive into buf, read() the header, then read them
    (valid until the next receive, and only for a message of n_joints joints).
    """

    def __init__(self, n_joints: int, capacity: int | None = None) -> None:
        self.n_joints = n_joints
        capacity = size(KIND_MEASUREMENT, n_joints) if capacity is None else capacity
        self.buf = np.zeros(max(capacity, size(KIND_MEASUREMENT, n_joints)), dtype=np.uint8)
        values = self.buf[HEADER.size:size(KIND_MEASUREMENT, n_joints)].view("<f8")
        self.q, self.qd, self.q_ref, self.qd_ref, self.qdd_ref = values.reshape(5, n_joints)
        self.tau = values[:n_joints]
        self._bytes = {kind: memoryview(self.buf)[:size(kind, n_joints)] for kind in _VALUES}

    def pack(self, kind: int, seq: int, t0_ns: int, t1_ns: int, period_ns: int, code: int = 0) -> memoryview:
        """Write the header of a kind message; the message's bytes (a view of buf)."""
        HEADER.pack_into(self.buf, 0, MAGIC, VERSION, kind, self.n_joints, seq, t0_ns, t1_ns, period_ns, code)
        return self._bytes[kind]

    def read(self, nbytes: int) -> tuple[int, int, int, int, int, int, int]:
        """header() of the nbytes received into buf."""
        return header(self.buf, nbytes)
