"""The start of a deployed run: agree on the configuration and a session, then start together.

Both agents send HELLO (config digest, algorithm, a random instance nonce) every 0.1 s. The
UAV picks the session id (its own nonce) and sends it in every frame's header; the USV sends
session 0 until it is admitted. On a matching HELLO the UAV admits that USV instance and
sends START ("begin in Δ s", the admitted instance) until then; the USV adopts the session
of the START addressed to it and starts Δ after receiving it. No clock synchronization is
needed. From then on each agent admits only frames of that session.

Start states: HELLO and START carry the sender's vehicle state, read when it is sent
(``own_state``; UAV x_h, USV x_b). The UAV keeps the newest state of the admitted USV's
HELLOs (which go on until its START arrives), the USV the state of the START it adopts; each
agent then assumes the other there until the other's first data frame (``Session.peer_state``),
instead of at ``initial.*`` of the config. The state is at most one HELLO period plus the start
delay old at step 0; simulated vehicles report ``initial.*`` exactly.

A mismatch (another config or algorithm) is reported to the peer with a BYE naming it, so
both agents say what differs. A restarted agent is not re-admitted: it finds its peer
already in another session (data frames of a session it is not in, or a START for another
instance) and stops with an error saying so; the running agent logs the new instance
(``peer_restarted``) and carries on with its session.
"""

from __future__ import annotations

import secrets
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..config.fields import MAX_POSITION_M, MAX_SPEED_MS
from ..errors import DmpcError
from ..roles import Role
from .admission import Decoder, Packet
from .codec import Bye, Encoder, Hello, Start, version_message


class HandshakeError(DmpcError):
    """The peer was not heard, runs another configuration or algorithm, or another session."""

    def __init__(self, message: str, told_peer: bool = False):
        super().__init__(message)
        self.told_peer = told_peer


def new_instance() -> int:
    """A random non-zero u32: this process's instance nonce (the UAV's is the session id)."""
    return secrets.randbelow(2**32 - 1) + 1


@dataclass(frozen=True)
class Session:
    t0: float
    """Start of step 0 on this process's monotonic clock."""
    session: int
    peer_instance: int
    peer_state: np.ndarray
    """The peer's vehicle state as it reported it (UAV x_h or USV x_b)."""


START_TIMEOUT_S = 30.0
"""Default wait (s) for the peer agent (and, deployed on MAVLink, for the autopilot)."""


@dataclass
class HandshakeOptions:
    start_timeout_s: float = START_TIMEOUT_S
    """Give up when the peer is not heard within this long."""
    start_delay_s: float = 0.5
    """UAV: start this long after admitting the USV."""
    hello_period_s: float = 0.1
    bye_repeats: int = 3


_DIFFERS = {"config_differs": "config differs: the {peer} agent runs another configuration "
                              "(one of: horizons and sample time, vehicles, costs, inner loop, "
                              "safety, solver, initial states, or the world — its settings or "
                              "its seed, world.seed or seed when world.seed is null); comms, "
                              "duration_s and seed alone may differ",
            "algorithm_differs": "algorithm differs: the {peer} agent runs another algorithm"}


class Handshake:
    """One agent's side of the handshake; :meth:`run` returns the Session or raises."""

    def __init__(self, role: str, digest: bytes, algorithm: str, transport, encoder: Encoder,
                 decoder: Decoder, instance: int, options: HandshakeOptions,
                 own_state: Callable[[], np.ndarray], clock=time.monotonic,
                 sleep=time.sleep):
        self.role, self.digest, self.algorithm = Role.parse(role), digest, algorithm
        self.leads = self.role.leads
        self.own_state = own_state
        self.transport, self.encoder, self.decoder = transport, encoder, decoder
        self.instance, self.options, self.clock, self.sleep = instance, options, clock, sleep
        self.peer = transport.peer.upper()
        self.peer_instance: int | None = None
        self.peer_state: np.ndarray | None = None
        self.t0: float | None = None
        self.session: int | None = instance if self.leads else None
        self.next_send = 0.0
        self.starts_sent = 0

    def run(self) -> Session:
        give_up = self.clock() + self.options.start_timeout_s
        while True:
            now = self.clock()
            if self.t0 is not None and (not self.leads or (now >= self.t0 and self.starts_sent)):
                return Session(self.t0, self.session, self.peer_instance, self.peer_state)
            if self.t0 is None and now > give_up:
                raise HandshakeError(self._silence())
            if now >= self.next_send:
                self.transport.send_control(self._announcement(now))
                self.next_send = now + self.options.hello_period_s
            for _, data in self.transport.receive():
                packet = self.decoder.accept(data)
                if packet is not None:
                    self._handle(packet)
            self.sleep(0.005)

    def _announcement(self, now: float) -> bytes:
        state = tuple(float(v) for v in self.own_state())
        if self.t0 is None:
            return self.encoder.control(Hello(self.digest, self.algorithm, self.instance, state))
        # The UAV repeats START with the remaining delay until t0.
        self.starts_sent += 1
        return self.encoder.control(Start(max(self.t0 - now, 0.0), self.peer_instance, state))

    def _handle(self, packet: Packet) -> None:
        h, message = packet.header, packet.message
        if isinstance(message, Bye):
            self._peer_stopped(message.reason)
        if self.leads:
            if h.session not in (0, self.session):
                raise HandshakeError(self._busy(h.session))
            if isinstance(message, Hello):
                self._hello(message)
            return
        if packet.is_data:
            raise HandshakeError(self._busy(h.session))
        if isinstance(message, Hello):
            self._hello(message)
        elif isinstance(message, Start) and self.t0 is None:
            if message.instance != self.instance:
                raise HandshakeError(f"the UAV agent admitted another USV agent (session "
                                     f"{h.session:#010x}); restart both agents")
            # The UAV's instance nonce is the session id.
            self.session = self.peer_instance = h.session
            self.peer_state = np.array(message.state, dtype=float)
            self.t0 = self.clock() + message.delay_s

    def _hello(self, hello: Hello) -> None:
        if hello.algorithm != self.algorithm:
            self._refuse("algorithm_differs", f"algorithm differs: the {self.peer} agent runs "
                                              f"{hello.algorithm}, this one {self.algorithm}")
        if hello.config_digest != self.digest[:len(hello.config_digest)]:
            self._refuse("config_differs", _DIFFERS["config_differs"].format(peer=self.peer))
        if self.leads and self.t0 is None:
            self.peer_instance = hello.instance
            self.t0 = self.clock() + self.options.start_delay_s
            self.next_send = 0.0  # START at once
        if self.leads and hello.instance == self.peer_instance:
            # The admitted USV's newest state: it says HELLO until the START reaches it.
            self.peer_state = np.array(hello.state, dtype=float)

    def _refuse(self, reason: str, message: str) -> None:
        """Tell the peer why (so both agents name the mismatch), then fail."""
        for _ in range(self.options.bye_repeats):
            self.transport.send_control(self.encoder.control(Bye(reason)))
            self.sleep(0.02)
        raise HandshakeError(message, told_peer=True)

    def _peer_stopped(self, reason: str) -> None:
        if reason in _DIFFERS:
            raise HandshakeError(_DIFFERS[reason].format(peer=self.peer))
        raise HandshakeError(f"the {self.peer} agent stopped ({reason}) before the start")

    def _busy(self, session: int) -> str:
        return (f"the {self.peer} agent is already in another session ({session:#010x}), "
                f"with another {self.role.upper()} agent or this one before a restart; "
                "restart both agents")

    def _silence(self) -> str:
        counts = self.decoder.counters
        if counts["auth"]:
            return (f"frames from the {self.peer} agent fail authentication ({counts['auth']}); "
                    "give both agents the same --key-file")
        if counts["version"]:
            return f"the {self.peer} agent: {version_message(self.decoder.peer_version)}"
        refused = {r: counts[r] for r in ("non_finite", "out_of_range") if counts[r]}
        if refused:
            return (f"the {self.peer} agent's start state is refused ("
                    + ", ".join(f"{r}, {n} frame(s)" for r, n in refused.items())
                    + f"): its vehicle reports a state that is not finite or beyond "
                      f"|p| <= {MAX_POSITION_M:g} m, |v| <= {MAX_SPEED_MS:g} m/s; check its telemetry")
        return (f"no {self.peer} agent heard within {self.options.start_timeout_s:g} s "
                "(check --peer/--listen)")
