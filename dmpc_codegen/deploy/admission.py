"""What a receiving agent admits: frames of its peer, of its session, of the expected shape,
finite, current, and not seen before.

The :class:`Decoder` turns bytes into the agents' message objects and rejects anything else
with a :class:`~.codec.DecodeError` whose ``reason`` it counts; it never raises anything
else, whatever the input. Replays and forged sequence numbers are caught by an RFC 4303-style
anti-replay window (:class:`ReplayWindow`), so that one bad frame costs at most one message.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from ..roles import Role
from .codec import DATA_KINDS, DecodeError, Frame, Header, Kind, control_record, data_message, \
    parse_frame, payload_values

REPLAY_WINDOW = 64
"""W: sequence numbers accepted behind the highest seen (if unseen), and at most ahead."""
RESYNC_STEPS = 16
"""After this many steps without an admitted frame the window re-anchors (see ReplayWindow)."""


@dataclass
class Expectation:
    """What a receiver accepts from its peer: (horizon, dim) per data kind and age limits.

    ``max_age_steps[kind]``: a message whose iteration index is more than this many steps
    behind the receiver's current step is stale (a trajectory whose plan ran out, an old
    state or input). ``max_lead_steps``: how far ahead of the receiver's clock the sender's
    step may be.
    """

    sender: Role
    shapes: dict[Kind, tuple[int, int]]
    max_age_steps: dict[Kind, int]
    max_lead_steps: int = 5


@dataclass(frozen=True)
class Packet:
    """An admitted frame: its header and the message object the agents understand."""

    header: Header
    message: object
    size: int

    @property
    def is_data(self) -> bool:
        return self.header.is_data


class ReplayWindow:
    """RFC 4303 anti-replay window over sequence numbers, W = ``size``.

    Admitted: an unseen number above highest − W, and none beyond highest + W. A forged
    number far ahead is thus rejected instead of moving the window (which would blind the
    receiver to the real frames behind it); one within the window costs at most the one real
    frame that carries the same number. A real gap longer than W (a link outage while the
    sender kept counting) would lock the peer out for good, so after ``resync_steps`` steps
    without an admitted frame the window re-anchors — but only on two frames that agree (the
    second at most W above the first), so one forged frame after a silence cannot move it: it
    is dropped as a ``resync_candidate`` and replaced by the next real one. A real resync
    costs the one frame that proposes it; a forgery costs at most that one real frame too.
    """

    def __init__(self, size: int = REPLAY_WINDOW, resync_steps: int = RESYNC_STEPS):
        self.size, self.resync_steps = size, resync_steps
        self.highest: int | None = None
        self.seen = 0  # bit i: highest − i was admitted
        self.last_step = 0
        self.resyncs = 0
        self.candidate: int | None = None
        """After a silence: the sequence number a frame proposed to re-anchor on."""

    def _idle(self, step: int | None) -> bool:
        return step is not None and step - self.last_step > self.resync_steps

    def check(self, seq: int, step: int | None) -> bool:
        """Raise DecodeError unless ``seq`` may be admitted; True if it re-anchors."""
        if self.highest is None:
            return True
        ahead = seq - self.highest
        if ahead > self.size or ahead <= -self.size:
            if self._idle(step):
                return self._confirm(seq)
            if ahead > 0:
                raise DecodeError("beyond_window", f"sequence number {seq} beyond "
                                                   f"{self.highest} + {self.size}")
            raise DecodeError("replay", f"sequence number {seq} behind {self.highest} − "
                                        f"{self.size}")
        if ahead <= 0 and self.seen >> -ahead & 1:
            raise DecodeError("duplicate", f"sequence number {seq} seen before")
        return False

    def _confirm(self, seq: int) -> bool:
        """Re-anchor on ``seq`` if it follows the pending candidate, else make it the candidate."""
        candidate, self.candidate = self.candidate, seq
        if candidate is not None and 0 < seq - candidate <= self.size:
            return True
        raise DecodeError("resync_candidate", f"sequence number {seq} proposes a resync; "
                                              "waiting for a second frame to confirm it")

    def admit(self, seq: int, step: int | None, anchor: bool) -> None:
        self.candidate = None
        if anchor:
            self.resyncs += self.highest is not None
            self.highest, self.seen = seq, 1
        elif seq > self.highest:
            self.seen = ((self.seen << (seq - self.highest)) | 1) & ((1 << self.size) - 1)
            self.highest = seq
        else:
            self.seen |= 1 << (self.highest - seq)
        if step is not None:
            self.last_step = step


@dataclass
class Decoder:
    """Bytes from the peer ──► Packet, or a DecodeError counted under its reason.

    ``session``: None admits frames of any session (the handshake); once set (:meth:`lock`)
    frames of another session are rejected as such. ``key``: require an HMAC tag.
    """

    expect: Expectation
    key: bytes | None = None
    session: int | None = None
    window: ReplayWindow = field(default_factory=ReplayWindow)
    counters: Counter = field(default_factory=Counter)
    peer_version: int | None = None
    """The wire version of the last frame refused for its version (None: none was)."""

    def lock(self, session: int) -> None:
        """From now on admit only frames of ``session``, with a fresh replay window."""
        self.session = session
        self.window = ReplayWindow(self.window.size, self.window.resync_steps)

    def decode(self, data: bytes, step: int | None = None) -> Packet:
        """Decode one frame; raises a DecodeError (and counts it) when rejected."""
        try:
            packet = self._admit(parse_frame(data, self.key), step)
        except DecodeError as exc:
            self.counters[exc.reason] += 1
            self.peer_version = getattr(exc, "version", self.peer_version)
            raise
        except Exception as exc:  # no input may crash the agent: counted, then refused
            self.counters["malformed"] += 1
            raise DecodeError("malformed", f"undecodable: {exc}") from None
        self.counters["accepted"] += 1
        return packet

    def accept(self, data: bytes, step: int | None = None) -> Packet | None:
        """Like :meth:`decode`, but returns None for a rejected frame."""
        try:
            return self.decode(data, step)
        except DecodeError:
            return None

    def rejected(self) -> int:
        return sum(v for k, v in self.counters.items() if k != "accepted")

    def _admit(self, frame: Frame, step: int | None) -> Packet:
        h = frame.header
        if h.sender != self.expect.sender:
            raise DecodeError("sender", f"sender {h.sender}, expected {self.expect.sender}", frame)
        if self.session is not None and h.session != self.session:
            raise DecodeError("session", f"session {h.session:#010x}, expected "
                                         f"{self.session:#010x}", frame)
        if h.kind in DATA_KINDS:
            message = data_message(frame, self._values(frame))
            self._check_age(h, step)
        else:
            message = control_record(frame)
        anchor = self.window.check(h.seq, step)
        self.window.admit(h.seq, step, anchor)
        return Packet(h, message, frame.size)

    def _values(self, frame: Frame) -> np.ndarray:
        h = frame.header
        shape = self.expect.shapes.get(h.kind)
        if shape is None:
            raise DecodeError("wrong_size", f"{h.kind.name.lower()} messages are not expected "
                                            "here", frame)
        if (h.horizon, h.dim) != shape:
            raise DecodeError("wrong_size", f"{h.kind.name.lower()} of horizon {h.horizon}, "
                                            f"dimension {h.dim}; expected {shape[0]}, {shape[1]}",
                              frame)
        values = payload_values(frame)
        if not np.all(np.isfinite(values)):
            raise DecodeError("non_finite", f"{int((~np.isfinite(values)).sum())} non-finite "
                                            "payload values", frame)
        return values

    def _check_age(self, h: Header, step: int | None) -> None:
        if step is None:
            return
        # The plan (or measurement) ages from the step it describes; the frame itself must
        # not come from the sender's future.
        age = step - h.iteration
        if age > self.expect.max_age_steps.get(h.kind, 0):
            raise DecodeError("stale", f"iteration {h.iteration} is {age} steps old at step {step}")
        if h.sent_step - step > self.expect.max_lead_steps:
            raise DecodeError("future", f"sent at step {h.sent_step}, "
                                        f"{h.sent_step - step} steps ahead of {step}")


_CENTRALIZED = {Role.UAV: (Kind.STATE, Role.USV.spec.start_state_dim),
                Role.USV: (Kind.INPUT, Role.USV.nu)}
"""Algorithm 1: what each role receives — the UAV the USV's state x_b, the USV its input."""


def expectation_for(role: str, config, algorithm: str) -> Expectation:
    """What ``role`` (the receiver) accepts from the other agent under ``algorithm``."""
    role = Role.parse(role)
    peer = role.peer
    if algorithm == "centralized":
        kind, dim = _CENTRALIZED[role]
        # A state or input older than a few sample periods is no longer a measurement.
        return Expectation(peer, {kind: (0, dim)}, {kind: 5})
    N = config.plan_horizon(algorithm)
    # The other vehicle's plan ran out N steps after its start: drop it after that.
    return Expectation(peer, {Kind.TRAJECTORY: (N, 4)}, {Kind.TRAJECTORY: N})
