"""The wire format between the deployed agents: versioned, compact, little-endian binary.

One message is a 26-byte header, a payload and a CRC-32 of both::

    offset size field
    0      2    magic b"DM"
    2      1    version (1)
    3      1    kind (Kind)
    4      1    sender (0 = uav, 1 = usv)
    5      1    flags (bit 0: payload is float32 instead of float64)
    6      4    sequence number, u32, per sender and starting at 0
    10     8    send time, f64 (Unix seconds, the sender's wall clock)
    18     4    iteration index, i32 (the step the trajectory/state/input belongs to)
    22     2    horizon length N, u16 (a trajectory has N + 1 rows; 0 for state/input)
    24     2    state dimension, u16 (columns of the payload; byte count for control kinds)
    26     ...  payload: (N + 1)·dim (trajectory) or dim (state/input) reals, row-major
    -4     4    CRC-32 (zlib) of everything before it

The :class:`Decoder` of a receiving agent turns bytes back into the agents' message objects
and rejects, with a specific :class:`DecodeError` subclass and a counter per reason, anything
malformed, of the wrong size or shape, non-finite, duplicate, out of order or stale. It never
raises anything else, whatever the input.
"""

from __future__ import annotations

import enum
import struct
import time
import zlib
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from ..agents.messages import InputMessage, StateMessage, TrajectoryMessage

MAGIC = b"DM"
VERSION = 1
HEADER = struct.Struct("<2sBBBBIdiHH")
CRC = struct.Struct("<I")
OVERHEAD = HEADER.size + CRC.size
FLAG_FLOAT32 = 0x01
SENDERS = ("uav", "usv")
CONFIG_DIGEST_BYTES = 8


class Kind(enum.IntEnum):
    TRAJECTORY = 1  # Algorithms 2 and 3: a predicted state trajectory x̄ (N + 1 rows)
    STATE = 2  # Algorithm 1, USV ──► UAV: the measured USV state x_b
    INPUT = 3  # Algorithm 1, UAV ──► USV: u_b*[0]
    HELLO = 16  # handshake: config digest + algorithm (control, never fault-injected)
    START = 17  # handshake: start the loop this many seconds after reception
    BYE = 18  # the sender stops (the UAV has landed, or gives up)


DATA_KINDS = (Kind.TRAJECTORY, Kind.STATE, Kind.INPUT)
ALGORITHM_CODES = {"centralized": 1, "distributed": 2, "cascade": 3}
BYE_REASONS = {1: "landed", 2: "duration", 3: "stopped"}
_CONTROL = {Kind.HELLO: struct.Struct(f"<{CONFIG_DIGEST_BYTES}sB"), Kind.START: struct.Struct("<d"),
            Kind.BYE: struct.Struct("<B")}


# --------------------------------------------------------------------------------------
# Errors: one subclass per rejection reason; ``reason`` is the counter key.
# --------------------------------------------------------------------------------------

class DecodeError(Exception):
    reason = "malformed"


class MalformedMessage(DecodeError):
    reason = "malformed"


class VersionMismatch(DecodeError):
    reason = "version"


class WrongSize(DecodeError):
    reason = "wrong_size"


class NonFinite(DecodeError):
    reason = "non_finite"


class UnexpectedSender(DecodeError):
    reason = "sender"


class Duplicate(DecodeError):
    reason = "duplicate"


class OutOfOrder(DecodeError):
    reason = "out_of_order"


class Stale(DecodeError):
    reason = "stale"


class FromTheFuture(DecodeError):
    reason = "future"


REASONS = ("malformed", "version", "wrong_size", "non_finite", "sender", "duplicate",
           "out_of_order", "stale", "future")


# --------------------------------------------------------------------------------------
# Records
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Hello:
    config_digest: bytes
    algorithm: str


@dataclass(frozen=True)
class Start:
    delay_s: float


@dataclass(frozen=True)
class Bye:
    reason: str


@dataclass(frozen=True)
class Packet:
    """A decoded message: the header fields and the message object the agents understand."""

    kind: Kind
    sender: str
    seq: int
    send_time: float
    iteration: int
    horizon: int
    dim: int
    message: object
    size: int

    @property
    def is_data(self) -> bool:
        return self.kind in DATA_KINDS


# --------------------------------------------------------------------------------------
# Encoding
# --------------------------------------------------------------------------------------

def _pack(kind: Kind, sender: str, seq: int, iteration: int, horizon: int, dim: int,
          payload: bytes, flags: int = 0, send_time: float | None = None) -> bytes:
    header = HEADER.pack(MAGIC, VERSION, int(kind), SENDERS.index(sender), flags,
                         seq & 0xFFFFFFFF, time.time() if send_time is None else send_time,
                         iteration, horizon, dim)
    body = header + payload
    return body + CRC.pack(zlib.crc32(body))


class Encoder:
    """Encodes one sender's messages with consecutive sequence numbers."""

    def __init__(self, sender: str, float32: bool = False):
        if sender not in SENDERS:
            raise ValueError(f"sender must be one of {SENDERS}, got {sender!r}")
        self.sender = sender
        self.dtype = np.dtype("<f4" if float32 else "<f8")
        self.flags = FLAG_FLOAT32 if float32 else 0
        self.seq = 0

    def _next(self) -> int:
        seq, self.seq = self.seq, self.seq + 1
        return seq

    def encode(self, message, send_time: float | None = None) -> bytes:
        """Bytes of an agent message (TrajectoryMessage, StateMessage or InputMessage)."""
        if isinstance(message, TrajectoryMessage):
            x = np.ascontiguousarray(message.trajectory, dtype=self.dtype)
            if x.ndim != 2 or x.shape[0] < 1:
                raise ValueError(f"a trajectory must be 2-D with rows, got shape {x.shape}")
            return _pack(Kind.TRAJECTORY, self.sender, self._next(), message.start_step,
                         x.shape[0] - 1, x.shape[1], x.tobytes(), self.flags, send_time)
        if isinstance(message, (StateMessage, InputMessage)):
            kind = Kind.STATE if isinstance(message, StateMessage) else Kind.INPUT
            v = np.ascontiguousarray(message.state if kind == Kind.STATE else message.input,
                                     dtype=self.dtype).ravel()
            return _pack(kind, self.sender, self._next(), message.step, 0, v.size, v.tobytes(),
                         self.flags, send_time)
        raise TypeError(f"cannot encode {type(message).__name__}")

    def control(self, record, iteration: int = 0) -> bytes:
        """Bytes of a Hello, Start or Bye."""
        if isinstance(record, Hello):
            kind, payload = Kind.HELLO, _CONTROL[Kind.HELLO].pack(
                record.config_digest[:CONFIG_DIGEST_BYTES], ALGORITHM_CODES[record.algorithm])
        elif isinstance(record, Start):
            kind, payload = Kind.START, _CONTROL[Kind.START].pack(record.delay_s)
        elif isinstance(record, Bye):
            code = {v: k for k, v in BYE_REASONS.items()}[record.reason]
            kind, payload = Kind.BYE, _CONTROL[Kind.BYE].pack(code)
        else:
            raise TypeError(f"not a control record: {type(record).__name__}")
        return _pack(kind, self.sender, self._next(), iteration, 0, len(payload), payload)


def message_size(kind: Kind, horizon: int, dim: int, float32: bool = False) -> int:
    """Bytes on the wire of one data message (before the transport's own framing)."""
    rows = horizon + 1 if kind == Kind.TRAJECTORY else 1
    return OVERHEAD + rows * dim * (4 if float32 else 8)


# --------------------------------------------------------------------------------------
# Decoding
# --------------------------------------------------------------------------------------

@dataclass
class Expectation:
    """What a receiver accepts from its peer: (horizon, dim) per data kind and age limits.

    ``max_age_steps[kind]``: a message whose iteration index is more than this many steps
    behind the receiver's current step is stale (a trajectory whose plan ran out, an old
    state or input). ``max_lead_steps``: how far ahead of the receiver's clock it may be.
    """

    sender: str
    shapes: dict[Kind, tuple[int, int]]
    max_age_steps: dict[Kind, int]
    max_lead_steps: int = 5


@dataclass
class Decoder:
    """Bytes from the peer ──► Packet, or a DecodeError counted under its reason."""

    expect: Expectation
    counters: Counter = field(default_factory=Counter)
    last_seq: int | None = None

    def decode(self, data: bytes, step: int | None = None) -> Packet:
        """Decode one message; raises a DecodeError subclass (and counts it) when rejected."""
        try:
            packet = self._decode(data, step)
        except DecodeError as exc:
            self.counters[exc.reason] += 1
            raise
        except Exception as exc:  # noqa: BLE001 (no input may crash the agent)
            self.counters["malformed"] += 1
            raise MalformedMessage(f"undecodable: {exc}") from None
        self.counters["accepted"] += 1
        return packet

    def accept(self, data: bytes, step: int | None = None) -> Packet | None:
        """Like :meth:`decode`, but returns None for a rejected message."""
        try:
            return self.decode(data, step)
        except DecodeError:
            return None

    def rejected(self) -> int:
        return sum(v for k, v in self.counters.items() if k != "accepted")

    def _decode(self, data: bytes, step: int | None) -> Packet:
        data = bytes(data)
        if len(data) < OVERHEAD:
            raise MalformedMessage(f"{len(data)} bytes is shorter than a header")
        magic, version, kind, sender, flags, seq, sent, iteration, horizon, dim = \
            HEADER.unpack_from(data)
        if magic != MAGIC:
            raise MalformedMessage(f"bad magic {magic!r}")
        if (crc := CRC.unpack_from(data, len(data) - CRC.size)[0]) != zlib.crc32(data[:-CRC.size]):
            raise MalformedMessage(f"CRC mismatch ({crc:#010x})")
        if version != VERSION:
            raise VersionMismatch(f"version {version}, expected {VERSION}")
        try:
            kind = Kind(kind)
        except ValueError:
            raise MalformedMessage(f"unknown kind {kind}") from None
        if sender >= len(SENDERS) or SENDERS[sender] != self.expect.sender:
            raise UnexpectedSender(f"sender {sender}, expected {self.expect.sender}")
        if flags & ~FLAG_FLOAT32:
            raise MalformedMessage(f"unknown flags {flags:#x}")
        if not np.isfinite(sent):
            raise NonFinite("send time is not finite")
        payload = data[HEADER.size:-CRC.size]
        if kind in DATA_KINDS:
            message = self._data(kind, flags, iteration, horizon, dim, payload)
        else:
            message = self._control(kind, dim, payload)
        if self.last_seq is not None:
            if seq == self.last_seq:
                raise Duplicate(f"sequence number {seq} seen before")
            if seq < self.last_seq:
                raise OutOfOrder(f"sequence number {seq} after {self.last_seq}")
        if kind in DATA_KINDS and step is not None:
            age = step - iteration
            if age > self.expect.max_age_steps.get(kind, 0):
                self.last_seq = seq
                raise Stale(f"iteration {iteration} is {age} steps old at step {step}")
            if -age > self.expect.max_lead_steps:
                raise FromTheFuture(f"iteration {iteration} is {-age} steps ahead of {step}")
        self.last_seq = seq
        return Packet(kind, SENDERS[sender], seq, sent, iteration, horizon, dim, message,
                      len(data))

    def _data(self, kind, flags, iteration, horizon, dim, payload):
        shape = self.expect.shapes.get(kind)
        if shape is None:
            raise WrongSize(f"{kind.name.lower()} messages are not expected here")
        if (horizon, dim) != shape:
            raise WrongSize(f"{kind.name.lower()} of horizon {horizon}, dimension {dim}; "
                            f"expected {shape[0]}, {shape[1]}")
        dtype = np.dtype("<f4" if flags & FLAG_FLOAT32 else "<f8")
        rows = horizon + 1 if kind == Kind.TRAJECTORY else 1
        if len(payload) != rows * dim * dtype.itemsize:
            raise WrongSize(f"payload of {len(payload)} bytes, expected "
                            f"{rows * dim * dtype.itemsize}")
        values = np.frombuffer(payload, dtype).astype(float)
        if not np.all(np.isfinite(values)):
            raise NonFinite(f"{int((~np.isfinite(values)).sum())} non-finite payload values")
        sender = self.expect.sender
        if kind == Kind.TRAJECTORY:
            return TrajectoryMessage(sender, iteration, values.reshape(rows, dim))
        if kind == Kind.STATE:
            return StateMessage(sender, iteration, values)
        return InputMessage(sender, iteration, values)

    def _control(self, kind, dim, payload):
        layout = _CONTROL[kind]
        if dim != layout.size or len(payload) != layout.size:
            raise WrongSize(f"{kind.name.lower()} payload of {len(payload)} bytes, "
                            f"expected {layout.size}")
        values = layout.unpack(payload)
        if kind == Kind.HELLO:
            codes = {v: k for k, v in ALGORITHM_CODES.items()}
            if values[1] not in codes:
                raise MalformedMessage(f"unknown algorithm code {values[1]}")
            return Hello(values[0], codes[values[1]])
        if kind == Kind.START:
            if not np.isfinite(values[0]) or not 0 <= values[0] < 60:
                raise NonFinite(f"start delay {values[0]} s")
            return Start(values[0])
        if values[0] not in BYE_REASONS:
            raise MalformedMessage(f"unknown stop reason {values[0]}")
        return Bye(BYE_REASONS[values[0]])


def expectation_for(role: str, config, algorithm: str) -> Expectation:
    """What ``role`` (the receiver) accepts from the other agent under ``algorithm``."""
    peer = "usv" if role == "uav" else "uav"
    if algorithm == "centralized":
        kind, dim = (Kind.STATE, 4) if role == "uav" else (Kind.INPUT, 2)
        # A state or input older than a few sample periods is no longer a measurement.
        return Expectation(peer, {kind: (0, dim)}, {kind: 5})
    N = config.plan_horizon(algorithm)
    # The other vehicle's plan ran out N steps after its start: drop it after that.
    return Expectation(peer, {Kind.TRAJECTORY: (N, 4)}, {Kind.TRAJECTORY: N})
