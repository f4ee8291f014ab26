"""The transport between the agents: a :class:`Transport` moves frames, with fault injection.

Two transports: :class:`ZenohTransport` (the network) and :class:`MemoryTransport` (two agents
in one process: tests, and the equivalence of a deployed pair with ``simulate``).

Zenoh: peer to peer, one key per direction.
Each agent opens a Zenoh session in peer mode with scouting (multicast and gossip) off and
explicit endpoints: it listens on ``--listen`` endpoints and connects to ``--peer`` endpoints
(``tcp/HOST:PORT``); one side listening and the other connecting is enough. It publishes on
``<prefix>/<self>`` and subscribes to ``<prefix>/<peer>``; received payloads are queued with
their arrival time for the agent loop to drain once per step.

Fault injection happens at the sender: a data message sent inside a drop window
(``--drop-window START:DURATION``, seconds since the start of the run) or lost with the loss
probability is never put on the wire. Control messages (handshake, stop) bypass it.
"""

from __future__ import annotations

import json
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ..dropouts import in_window
from ..errors import DmpcError
from ..roles import ROLES, Role


class TransportError(DmpcError):
    """The transport could not be opened (bad endpoint, port in use, ...)."""


def parse_drop_window(text: str) -> tuple[float, float]:
    """'START:DURATION' (seconds) ──► (start, duration)."""
    try:
        start, duration = (float(v) for v in text.split(":"))
    except ValueError:
        raise DmpcError(f"--drop-window: expected START:DURATION in seconds, got {text!r}") from None
    if not (np.isfinite(start) and np.isfinite(duration)) or start < 0 or duration < 0:
        raise DmpcError(f"--drop-window: START and DURATION must be non-negative, got {text!r}")
    return start, duration


def check_endpoint(endpoint: str, option: str) -> str:
    """Zenoh locators look like tcp/127.0.0.1:7447 (or udp/…, tcp/[::1]:7447)."""
    proto, sep, address = endpoint.partition("/")
    host, colon, port = address.rpartition(":")
    if not sep or proto not in ("tcp", "udp", "tls", "quic") or not colon or not host \
            or not port.isdigit() or not 0 < int(port) < 65536:
        raise DmpcError(f"{option}: expected an endpoint like tcp/127.0.0.1:7447, got {endpoint!r}")
    return endpoint


def check_prefix(prefix: str) -> str:
    """A Zenoh key prefix: non-empty chunks separated by '/', no wildcard or reserved sign."""
    if not prefix or not all(prefix.split("/")) or any(c in prefix for c in "*$#?"):
        raise DmpcError(f"--prefix: expected a key like dmpc or fleet/pair1 (no empty part, "
                        f"leading or trailing '/', nor '*', '$', '#', '?'), got {prefix!r}")
    return prefix


def check_link(listen: list[str], peers: list[str], prefix: str) -> None:
    """The Zenoh options of an agent: at least one endpoint, each a locator, and the prefix."""
    if not listen and not peers:
        raise DmpcError("give at least one --listen or --peer endpoint")
    for endpoint in listen:
        check_endpoint(endpoint, "--listen")
    for endpoint in peers:
        check_endpoint(endpoint, "--peer")
    check_prefix(prefix)


@dataclass
class FaultInjector:
    """Sender-side faults: drop windows (s since the run's start) and Bernoulli loss."""

    sample_time: float
    windows: list[tuple[float, float]] = field(default_factory=list)
    loss_probability: float = 0.0
    seed: int = 0

    def __post_init__(self):
        if not 0.0 <= self.loss_probability <= 1.0:
            raise DmpcError(f"--loss: must be in [0, 1], got {self.loss_probability}")
        self.rng = np.random.default_rng(self.seed)

    def in_window(self, step: int) -> bool:
        return in_window(step, self.sample_time, self.windows)

    def verdict(self, step: int) -> str | None:
        """None to send, else why the message is dropped ('window' or 'loss')."""
        draw = self.rng.random()  # one draw per message, as in the simulated link
        if self.in_window(step):
            return "window"
        if draw < self.loss_probability:
            return "loss"
        return None


@dataclass
class TransportCounters:
    sent: int = 0
    """Data messages the agent asked to send (before fault injection)."""
    lost: int = 0
    """Of those, dropped by fault injection (window + loss)."""
    dropped_window: int = 0
    dropped_loss: int = 0
    on_wire: int = 0
    """Data and control messages actually put on the wire."""
    bytes_on_wire: int = 0
    received: int = 0
    """Messages that arrived from the peer (accepted or not)."""


class Transport(Protocol):
    """One agent's end of the link to its peer."""

    role: Role
    peer: Role
    faults: FaultInjector | None
    counters: TransportCounters

    def send(self, data: bytes, step: int | None) -> bool:
        """Send a data frame of ``step`` through fault injection; False if it was dropped."""
        ...

    def send_control(self, data: bytes) -> None:
        """Handshake and stop frames: never fault-injected."""
        ...

    def receive(self) -> list[tuple[float, bytes]]:
        """Everything that arrived since the last call: (arrival time, bytes), oldest first."""
        ...

    def close(self) -> None: ...


def _inject(counters: TransportCounters, faults: FaultInjector | None, step: int | None) -> bool:
    """Count a data frame to send; False when fault injection drops it (counted why)."""
    counters.sent += 1
    verdict = faults.verdict(step) if faults and step is not None else None
    if verdict is None:
        return True
    counters.lost += 1
    setattr(counters, f"dropped_{verdict}", getattr(counters, f"dropped_{verdict}") + 1)
    return False


def zenoh_config(listen: list[str], peers: list[str]):
    import zenoh  # only the deployed agents need it: not on every import of deploy

    config = zenoh.Config()
    config.insert_json5("mode", json.dumps("peer"))
    config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    config.insert_json5("connect/endpoints", json.dumps(list(peers)))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    return config


class ZenohTransport:
    """pub/sub per direction over one Zenoh peer session; receive() drains the queue."""

    def __init__(self, role: str, listen: list[str], peers: list[str],
                 faults: FaultInjector | None = None, prefix: str = "dmpc"):
        import zenoh  # as in zenoh_config

        role = Role.parse(role)
        check_link(listen, peers, prefix)
        self.role, self.peer = role, role.peer
        self.faults = faults
        self.counters = TransportCounters()
        self.queue: deque[tuple[float, bytes]] = deque()
        try:
            self.session = zenoh.open(zenoh_config(listen, peers))
        except Exception as exc:  # zenoh raises its own ZError, with the reason
            raise TransportError(f"cannot open the Zenoh session (listen {listen}, peer "
                                 f"{peers}): {exc}") from None
        self.subscriber = self.session.declare_subscriber(f"{prefix}/{self.peer}", self._on_sample)
        self.publisher = self.session.declare_publisher(
            f"{prefix}/{role}", express=True, priority=zenoh.Priority.REAL_TIME,
            congestion_control=zenoh.CongestionControl.DROP)

    def _on_sample(self, sample) -> None:
        # Runs on a Zenoh thread: stamp and queue, nothing else (deque.append is atomic).
        self.queue.append((time.time(), sample.payload.to_bytes()))

    def send(self, data: bytes, step: int | None) -> bool:
        """Send a data message of ``step`` through fault injection; False if dropped."""
        if not _inject(self.counters, self.faults, step):
            return False
        self._put(data)
        return True

    def send_control(self, data: bytes) -> None:
        """Handshake and stop messages: never fault-injected."""
        self._put(data)

    def _put(self, data: bytes) -> None:
        self.publisher.put(data)
        self.counters.on_wire += 1
        self.counters.bytes_on_wire += len(data)

    def receive(self) -> list[tuple[float, bytes]]:
        """Everything that arrived since the last call: (arrival Unix time, bytes), oldest first."""
        items = []
        while self.queue:
            items.append(self.queue.popleft())
        self.counters.received += len(items)
        return items

    def connected(self) -> bool:
        return bool(list(self.session.info.peers_zid()))

    def close(self) -> None:
        try:
            self.session.close()
        except Exception:  # closing twice, or after the peer died, is fine
            pass


class MemoryTransport:
    """One agent's end of an in-process link; :func:`memory_pair` makes both ends.

    Frames are stamped with ``clock()`` when sent and handed out by :meth:`receive` once they
    are older than their delivery time: ``latency_s`` for data frames, any time at all for
    control frames. With a fake clock shared by two agents this is the simulator's link: a
    frame sent in step k is seen in step k + 1 (latency below T_s minus the agents' start
    offset, which the handshake keeps to one poll period)."""

    def __init__(self, role: Role | str, inbox: deque, outbox: deque,
                 faults: FaultInjector | None = None, clock: Callable[[], float] = time.time,
                 latency_s: float = 0.0):
        self.role = Role.parse(role)
        self.peer = self.role.peer
        self.inbox, self.outbox, self.faults = inbox, outbox, faults
        self.clock, self.latency_s = clock, latency_s
        self.counters = TransportCounters()

    def send(self, data: bytes, step: int | None) -> bool:
        if not _inject(self.counters, self.faults, step):
            return False
        self._put(data, self.latency_s)
        return True

    def send_control(self, data: bytes) -> None:
        self._put(data, 0.0)

    def _put(self, data: bytes, latency: float) -> None:
        self.outbox.append((self.clock() + latency, data))
        self.counters.on_wire += 1
        self.counters.bytes_on_wire += len(data)

    def receive(self) -> list[tuple[float, bytes]]:
        # Each end may run in its own thread: only the deque's atomic operations are used, and
        # frames not yet due go back in front of any the peer appended meanwhile.
        now, items, early = self.clock(), [], []
        while self.inbox:
            item = self.inbox.popleft()
            (items if item[0] < now else early).append(item)
        self.inbox.extendleft(reversed(early))
        self.counters.received += len(items)
        return items

    def close(self) -> None:
        pass


def memory_pair(faults: dict | None = None, clock: Callable[[], float] = time.time,
                latency_s: float = 0.0) -> dict[Role, MemoryTransport]:
    """Both ends of one in-process link: {role: its transport}; ``faults``: {role: the
    FaultInjector of what that role sends}."""
    up, down = deque(), deque()
    faults = faults or {}
    queues = {Role.UAV: (down, up), Role.USV: (up, down)}
    return {role: MemoryTransport(role, *queues[role], faults.get(role), clock, latency_s)
            for role in ROLES}
