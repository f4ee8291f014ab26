"""The wire format between the deployed agents: versioned, compact, little-endian binary.

One frame is a 34-byte header, a payload, an optional authentication tag and a CRC-32::

    offset size field
    0      2    magic b"DM"
    2      1    version (4)
    3      1    kind (Kind)
    4      1    sender (0 = uav, 1 = usv)
    5      1    flags (bit 0: payload is float32 instead of float64; bit 1: HMAC tag present;
                bit 2: a deck forecast follows the payload)
    6      4    session id, u32, chosen by the UAV in the handshake (0: none yet)
    10     4    sequence number, u32, per sender and process, starting at 0
    14     8    send time, f64 (Unix seconds, the sender's wall clock)
    22     4    iteration index, i32 (the step the trajectory starts at / the state belongs to)
    26     4    sent step, i32 (the sender's step when it sent the frame)
    30     2    horizon length N, u16 (a trajectory has N + 1 rows; 0 for state/input)
    32     2    state dimension, u16 (columns of the payload; byte count for control kinds)
    34     ...  payload: (N + 1)·dim (trajectory) or dim (state/input) reals, row-major
    ...    ...  deck forecast (flag bit 2; a USV trajectory or state only): converged (u8),
                dt (f64, s), entries M (u16), then M f64 each of ẑ_pad, ż̂_pad, tilt (deg),
                σ_z, σ_ż, σ_tilt; entry 0 is the pad at the sent step
    ...    16   HMAC-SHA256 of everything before it, truncated (only with a shared key)
    -4     4    CRC-32 (zlib) of everything before it

The CRC detects damaged frames; it is **not** authentication: anyone who can put bytes on
the link can write a frame with a valid CRC. With a shared key both agents add and require
the HMAC tag.

Control payloads (``dim`` = their byte count): HELLO = config digest (8 bytes), algorithm
code (u8), instance nonce (u32), start state (4 × f64); START = delay (f64, s), admitted USV
instance (u32), start state (4 × f64); BYE = reason code (u8). The start state is the
sender's vehicle as it reads now — UAV x_h = [p_x, p_y, u, v], USV x_b = [p_x, p_y, v_x, v_y]
(ENU, m and m/s) — what the peer assumes until the sender's first data frame (version 3
added it; version 2 assumed ``initial.*`` of the config). Version 4 added the deck forecast
(``landing.deck: predicted``); a frame of another version is refused as ``version``, naming
both.

This module only packs and parses frames (layout, magic, CRC, tag, version,
kind, flags, payload length); what a receiver admits is :mod:`.admission`.
"""

from __future__ import annotations

import enum
import hashlib
import hmac
import struct
import time
import zlib
from dataclasses import dataclass

import numpy as np

from ..agents.messages import InputMessage, StateMessage, TrajectoryMessage, message_step
from ..estimation.deck import DeckForecast
from ..config.fields import MAX_POSITION_M, MAX_SPEED_MS
from ..roles import ROLES, Role

MAGIC = b"DM"
VERSION = 4
HEADER = struct.Struct("<2sBBBBIIdiiHH")
CRC = struct.Struct("<I")
TAG_BYTES = 16
OVERHEAD = HEADER.size + CRC.size
FLAG_FLOAT32 = 0x01
FLAG_HMAC = 0x02
FLAG_DECK = 0x04
FLAGS = FLAG_FLOAT32 | FLAG_HMAC | FLAG_DECK
DECK_HEAD = struct.Struct("<BdH")
"""converged, dt, entries M of a deck forecast block."""
DECK_ARRAYS = ("height", "vertical_speed", "tilt_deg", "sigma_height", "sigma_vertical_speed",
               "sigma_tilt_deg")
"""The DeckForecast fields of the block, in order (M float64 each)."""
DECK_LIMITS = {"height": 100.0, "vertical_speed": 50.0, "tilt_deg": 90.0, "sigma_height": 100.0,
               "sigma_vertical_speed": 50.0, "sigma_tilt_deg": 90.0}
"""|value| bounds of a received forecast (m, m/s, deg): beyond them it is no deck's motion."""
CONFIG_DIGEST_BYTES = 8
MIN_KEY_BYTES = 16
START_STATE_DIM = 4
"""Reals of the start state in HELLO and START: x_h (UAV) or x_b (USV)."""


class Kind(enum.IntEnum):
    TRAJECTORY = 1  # Algorithms 2 and 3: a predicted state trajectory x̄ (N + 1 rows)
    STATE = 2  # Algorithm 1, USV ──► UAV: the measured USV state x_b
    INPUT = 3  # Algorithm 1, UAV ──► USV: u_b*[0]
    HELLO = 16  # handshake: config digest, algorithm, instance nonce, the sender's state
    START = 17  # handshake: the admitted USV instance starts this many seconds after
    #              reception; the UAV's state
    BYE = 18  # the sender stops (landed, out of time, stopped, or the handshake failed)


DATA_KINDS = (Kind.TRAJECTORY, Kind.STATE, Kind.INPUT)
ALGORITHM_CODES = {"centralized": 1, "distributed": 2, "cascade": 3}
BYE_REASONS = {1: "landed", 2: "duration", 3: "stopped", 4: "config_differs",
               5: "algorithm_differs"}
_CONTROL = {Kind.HELLO: struct.Struct(f"<{CONFIG_DIGEST_BYTES}sBI{START_STATE_DIM}d"),
            Kind.START: struct.Struct(f"<dI{START_STATE_DIM}d"), Kind.BYE: struct.Struct("<B")}

REASONS = ("malformed", "version", "auth", "wrong_size", "non_finite", "out_of_range", "sender",
           "session", "duplicate", "replay", "beyond_window", "stale", "future")
"""Why a frame is rejected: each is a counter key of the receiving decoder."""


class DecodeError(Exception):
    """A rejected frame; ``reason`` is one of REASONS, ``frame`` the parsed frame if any."""

    def __init__(self, reason: str, detail: str, frame: Frame | None = None):
        super().__init__(f"{reason}: {detail}")
        self.reason, self.frame = reason, frame


class VersionError(DecodeError):
    """A frame of another wire version (``version``: the peer's)."""

    def __init__(self, version: int):
        super().__init__("version", version_message(version))
        self.version = version


def version_message(version: int) -> str:
    """The one line that names both versions of a refused peer."""
    return (f"the peer speaks wire version {version}, this agent version {VERSION} "
            f"(version 4 carries the USV's deck forecast); run the same release on both")


# --------------------------------------------------------------------------------------
# Records
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Hello:
    config_digest: bytes
    algorithm: str
    instance: int
    """A random nonce per agent process: a new one means the peer was restarted."""
    state: tuple[float, ...]
    """The sender's vehicle state now (x_h or x_b, START_STATE_DIM reals)."""


@dataclass(frozen=True)
class Start:
    delay_s: float
    instance: int
    """The USV instance admitted (the session id travels in the header)."""
    state: tuple[float, ...]
    """The UAV's state x_h when it sent the START."""


@dataclass(frozen=True)
class Bye:
    reason: str


@dataclass(frozen=True)
class Header:
    kind: Kind
    sender: Role
    flags: int
    session: int
    seq: int
    send_time: float
    iteration: int
    sent_step: int
    horizon: int
    dim: int

    @property
    def is_data(self) -> bool:
        return self.kind in DATA_KINDS


@dataclass(frozen=True)
class Frame:
    """A parsed frame: its header and raw payload (not yet admitted)."""

    header: Header
    payload: bytes
    size: int


# --------------------------------------------------------------------------------------
# Encoding
# --------------------------------------------------------------------------------------

def _tag(key: bytes, body: bytes) -> bytes:
    return hmac.new(key, body, hashlib.sha256).digest()[:TAG_BYTES]


def check_key(key: bytes | None) -> bytes | None:
    if key is not None and len(key) < MIN_KEY_BYTES:
        raise ValueError(f"a link key needs at least {MIN_KEY_BYTES} bytes, got {len(key)}")
    return key


class Encoder:
    """Encodes one sender's frames with consecutive sequence numbers (2³² frames: 6.8 years
    at 20 Hz, so they never wrap within a session)."""

    def __init__(self, sender: Role | str, float32: bool = False, session: int = 0,
                 key: bytes | None = None):
        if sender not in ROLES:
            raise ValueError(f"sender must be one of {', '.join(ROLES)}, got {sender!r}")
        self.sender, self.session, self.key = Role(sender), session, check_key(key)
        self.dtype = np.dtype("<f4" if float32 else "<f8")
        self.flags = (FLAG_FLOAT32 if float32 else 0) | (FLAG_HMAC if key else 0)
        self.seq = 0

    def _frame(self, kind: Kind, iteration: int, sent_step: int, horizon: int, dim: int,
               payload: bytes, send_time: float | None, flags: int = 0) -> bytes:
        seq, self.seq = self.seq, self.seq + 1
        body = HEADER.pack(MAGIC, VERSION, int(kind), self.sender.spec.wire_id, self.flags | flags,
                           self.session, seq & 0xFFFFFFFF,
                           time.time() if send_time is None else send_time,
                           iteration, sent_step, horizon, dim) + payload
        if self.key:
            body += _tag(self.key, body)
        return body + CRC.pack(zlib.crc32(body))

    def encode(self, message, send_time: float | None = None, sent_step: int | None = None) -> bytes:
        """Bytes of an agent message (TrajectoryMessage, StateMessage or InputMessage);
        ``sent_step`` defaults to :func:`message_step`."""
        sent = message_step(message) if sent_step is None else sent_step
        if isinstance(message, TrajectoryMessage):
            x = np.ascontiguousarray(message.trajectory, dtype=self.dtype)
            if x.ndim != 2 or x.shape[0] < 1:
                raise ValueError(f"a trajectory must be 2-D with rows, got shape {x.shape}")
            deck, flags = _deck_block(message.deck, sent)
            return self._frame(Kind.TRAJECTORY, message.start_step, sent, x.shape[0] - 1,
                               x.shape[1], x.tobytes() + deck, send_time, flags)
        if isinstance(message, (StateMessage, InputMessage)):
            kind = Kind.STATE if isinstance(message, StateMessage) else Kind.INPUT
            v = np.ascontiguousarray(message.state if kind == Kind.STATE else message.input,
                                     dtype=self.dtype).ravel()
            deck, flags = _deck_block(getattr(message, "deck", None), sent)
            return self._frame(kind, message.step, sent, 0, v.size, v.tobytes() + deck,
                               send_time, flags)
        raise TypeError(f"cannot encode {type(message).__name__}")

    def control(self, record, step: int = 0) -> bytes:
        """Bytes of a Hello, Start or Bye sent at ``step``."""
        if isinstance(record, Hello):
            kind, values = Kind.HELLO, (record.config_digest[:CONFIG_DIGEST_BYTES],
                                        ALGORITHM_CODES[record.algorithm], record.instance,
                                        *_start_state(record.state))
        elif isinstance(record, Start):
            kind, values = Kind.START, (record.delay_s, record.instance, *_start_state(record.state))
        elif isinstance(record, Bye):
            kind, values = Kind.BYE, ({v: k for k, v in BYE_REASONS.items()}[record.reason],)
        else:
            raise TypeError(f"not a control record: {type(record).__name__}")
        payload = _CONTROL[kind].pack(*values)
        return self._frame(kind, step, step, 0, len(payload), payload, None)


def _deck_block(forecast: DeckForecast | None, sent_step: int) -> tuple[bytes, int]:
    """(bytes, flag) of a message's deck forecast; (b"", 0) without one. Entry 0 is the pad
    at the sent step (what the receiver takes as ``valid_from_step``)."""
    if forecast is None:
        return b"", 0
    if forecast.valid_from_step != sent_step:
        raise ValueError(f"a deck forecast from step {forecast.valid_from_step} on a message "
                         f"sent at step {sent_step}")
    if len(forecast.height) > 0xFFFF:
        raise ValueError(f"a deck forecast of {len(forecast.height)} entries (at most 65535)")
    arrays = np.concatenate([np.asarray(getattr(forecast, n), dtype="<f8") for n in DECK_ARRAYS])
    head = DECK_HEAD.pack(int(forecast.converged), float(forecast.dt), len(forecast.height))
    return head + arrays.tobytes(), FLAG_DECK


def _start_state(state) -> tuple[float, ...]:
    values = tuple(float(v) for v in np.ravel(state))
    if len(values) != START_STATE_DIM:
        raise ValueError(f"a start state has {START_STATE_DIM} values, got {len(values)}")
    return values


def message_size(kind: Kind, horizon: int, dim: int, float32: bool = False,
                 authenticated: bool = False, deck_entries: int = 0) -> int:
    """Bytes on the wire of one data frame (before the transport's own framing), with a deck
    forecast of ``deck_entries`` entries (0: none)."""
    rows = horizon + 1 if kind == Kind.TRAJECTORY else 1
    deck = DECK_HEAD.size + 8 * len(DECK_ARRAYS) * deck_entries if deck_entries else 0
    return (OVERHEAD + rows * dim * (4 if float32 else 8) + deck
            + (TAG_BYTES if authenticated else 0))


# --------------------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------------------

def parse_frame(data: bytes, key: bytes | None = None) -> Frame:
    """Bytes ──► Frame; raises DecodeError for anything that is not a well-formed frame of this VERSION
    (and, with ``key``, one without a valid tag)."""
    data = bytes(data)
    if len(data) < OVERHEAD:
        raise DecodeError("malformed", f"{len(data)} bytes is shorter than a header")
    magic, version, kind, sender, flags, session, seq, sent, iteration, sent_step, horizon, dim = \
        HEADER.unpack_from(data)
    if magic != MAGIC:
        raise DecodeError("malformed", f"bad magic {magic!r}")
    if (crc := CRC.unpack_from(data, len(data) - CRC.size)[0]) != zlib.crc32(data[:-CRC.size]):
        raise DecodeError("malformed", f"CRC mismatch ({crc:#010x})")
    if version != VERSION:
        raise VersionError(version)
    if flags & ~FLAGS:
        raise DecodeError("malformed", f"unknown flags {flags:#x}")
    end = len(data) - CRC.size
    if flags & FLAG_HMAC:
        end -= TAG_BYTES
    _check_tag(data, end, key, bool(flags & FLAG_HMAC))
    try:
        kind = Kind(kind)
    except ValueError:
        raise DecodeError("malformed", f"unknown kind {kind}") from None
    if sender >= len(ROLES):
        raise DecodeError("sender", f"sender {sender}")
    if not np.isfinite(sent):
        raise DecodeError("non_finite", "send time is not finite")
    if flags & FLAG_DECK and kind not in (Kind.TRAJECTORY, Kind.STATE):
        raise DecodeError("malformed", f"a deck forecast on a {kind.name.lower()} frame")
    header = Header(kind, ROLES[sender], flags, session, seq, sent, iteration, sent_step,
                    horizon, dim)
    return Frame(header, data[HEADER.size:end], len(data))


def _check_tag(data: bytes, end: int, key: bytes | None, tagged: bool) -> None:
    if end < HEADER.size:
        raise DecodeError("malformed", "frame too short for its tag")
    if key is None:
        if tagged:
            raise DecodeError("auth", "authenticated frame, but no link key here")
        return
    if not tagged:
        raise DecodeError("auth", "frame without an authentication tag")
    if not hmac.compare_digest(data[end:end + TAG_BYTES], _tag(key, data[:end])):
        raise DecodeError("auth", "authentication tag mismatch (another link key?)")


def payload_values(frame: Frame) -> np.ndarray:
    """The reals of a data frame (rows × dim), checked against the header's shape."""
    h = frame.header
    dtype = np.dtype("<f4" if h.flags & FLAG_FLOAT32 else "<f8")
    rows = h.horizon + 1 if h.kind == Kind.TRAJECTORY else 1
    size = rows * h.dim * dtype.itemsize
    if len(frame.payload) != size and not (h.flags & FLAG_DECK and len(frame.payload) > size):
        raise DecodeError("wrong_size", f"payload of {len(frame.payload)} bytes, expected "
                                        f"{size}", frame)
    return np.frombuffer(frame.payload[:size], dtype).astype(float).reshape(rows, h.dim)


def deck_forecast(frame: Frame) -> DeckForecast | None:
    """The deck forecast after a data frame's payload (None without the flag), checked for
    length, finiteness and range."""
    h = frame.header
    if not h.flags & FLAG_DECK:
        return None
    dtype_size = 4 if h.flags & FLAG_FLOAT32 else 8
    block = frame.payload[(h.horizon + 1 if h.kind == Kind.TRAJECTORY else 1) * h.dim * dtype_size:]
    if len(block) < DECK_HEAD.size:
        raise DecodeError("wrong_size", f"deck forecast of {len(block)} bytes", frame)
    converged, dt, entries = DECK_HEAD.unpack_from(block)
    expected = DECK_HEAD.size + 8 * len(DECK_ARRAYS) * entries
    if not entries or len(block) != expected or converged > 1:
        raise DecodeError("wrong_size", f"deck forecast of {len(block)} bytes, {entries} "
                                        f"entries (expected {expected} bytes, converged 0/1)", frame)
    arrays = np.frombuffer(block[DECK_HEAD.size:], "<f8").astype(float).reshape(-1, entries)
    if not (np.isfinite(arrays).all() and np.isfinite(dt)):
        raise DecodeError("non_finite", "deck forecast values are not finite", frame)
    for name, values in zip(DECK_ARRAYS, arrays):
        low = 0.0 if name.startswith("sigma") or name == "tilt_deg" else -DECK_LIMITS[name]
        if values.min() < low or values.max() > DECK_LIMITS[name]:
            raise DecodeError("out_of_range", f"deck forecast {name} outside [{low:g}, "
                                              f"{DECK_LIMITS[name]:g}]", frame)
    if not 0 < dt <= 10.0:
        raise DecodeError("out_of_range", f"deck forecast dt {dt} s outside (0, 10]", frame)
    return DeckForecast(*arrays, dt=dt, converged=bool(converged), valid_from_step=h.sent_step)


def data_message(frame: Frame, values: np.ndarray):
    """The agents' message object of a data frame (with its deck forecast, if it has one)."""
    h = frame.header
    if h.kind == Kind.TRAJECTORY:
        return TrajectoryMessage(h.sender, h.iteration, values, sent_step=h.sent_step,
                                 deck=deck_forecast(frame))
    if h.kind == Kind.STATE:
        return StateMessage(h.sender, h.iteration, values.ravel(), deck_forecast(frame))
    return InputMessage(h.sender, h.iteration, values.ravel())


def control_record(frame: Frame):
    """The Hello, Start or Bye of a control frame."""
    kind, payload = frame.header.kind, frame.payload
    layout = _CONTROL[kind]
    if frame.header.dim != layout.size or len(payload) != layout.size:
        raise DecodeError("wrong_size", f"{kind.name.lower()} payload of {len(payload)} bytes, "
                                        f"expected {layout.size}", frame)
    values = layout.unpack(payload)
    if kind in (Kind.HELLO, Kind.START):
        values, state = values[:-START_STATE_DIM], values[-START_STATE_DIM:]
        if not np.all(np.isfinite(state)):
            raise DecodeError("non_finite", f"{kind.name.lower()} start state {state}", frame)
        # The bounds a config's initial.* must meet: a state no config could hold is not assumed.
        if max(map(abs, state[:2])) > MAX_POSITION_M or max(map(abs, state[2:])) > MAX_SPEED_MS:
            raise DecodeError("out_of_range", f"{kind.name.lower()} start state {state} beyond "
                                              f"|p| <= {MAX_POSITION_M:g} m, |v| <= {MAX_SPEED_MS:g} m/s",
                              frame)
    if kind == Kind.HELLO:
        codes = {v: k for k, v in ALGORITHM_CODES.items()}
        if values[1] not in codes:
            raise DecodeError("malformed", f"unknown algorithm code {values[1]}", frame)
        return Hello(values[0], codes[values[1]], values[2], state)
    if kind == Kind.START:
        if not np.isfinite(values[0]) or not 0 <= values[0] < 60:
            raise DecodeError("non_finite", f"start delay {values[0]} s", frame)
        return Start(*values, state)
    if values[0] not in BYE_REASONS:
        raise DecodeError("malformed", f"unknown stop reason {values[0]}", frame)
    return Bye(BYE_REASONS[values[0]])
