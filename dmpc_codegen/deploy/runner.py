"""The real-time loop of one deployed agent (UAV or USV).

Per step k, at wall time t0 + k·T_s: drain and decode what arrived, run the agent's turn
(:mod:`dmpc_codegen.turn`, the simulator's own: read the vehicle, stop rule, agent step, guard,
hold or apply, plan), send its outbox, and log. The runner adds only the clock, the
transport, the handshake and the log. A step whose work ends later than T_s after its start time is an overrun (counted, logged);
ticks that have already passed are skipped (the vehicle holds its command through them), so
the iteration index always means the same instant on both agents.

Start: :mod:`.handshake` (nothing heard within the start timeout is an error). Stop
(:class:`~dmpc_codegen.plants.StopReason`): the UAV stops when the turn's stop rule says it
has landed (or at duration_s) and says BYE; the USV stops on BYE, at duration_s, or when the
UAV has been silent for the silence timeout; either stops at the step after a hold. Log:
:mod:`.log` (each step's row, and the agent's own plan whenever its step emitted one).
``observer``: called with (row, plan or None) after each logged row (``agent --foxglove``;
it must not block).

Deck history (``landing.deck: predicted``): the deck samples the USV's vehicle already has
(a simulated sensor's ``world.sensors.deck.history_s``, those a MAVLink USV kept while
waiting) are fed to its predictor before step 0, :data:`DECK_INGEST_CHUNK` at a time, so that
step 0 costs a normal step: before the handshake, all those it can time already (a simulated
sensor's; the peer waits for the USV's HELLO meanwhile, the vehicle kept in standby); then in
the handshake's and the start delay's waits, chunk by chunk while each wait lasts, so HELLOs
and set-points keep their period (a MAVLink USV's: the run's clock times them only once the
start is agreed). The predictor sees the samples in the order step 0 would have given them,
so its forecasts are those of ``simulate``; the footer counts them
(``deck_samples_before_start``).

Start states: each agent assumes the other where the other's vehicle said it was in the
handshake (:mod:`.handshake`), logged as ``peer_start_state`` in the header.

No plan left: when a solve behind the command failed and the last good plan is used up
(``StepOutput.no_plan``), the command is not applied: the vehicle is told to hold
(``Vehicle.hold``; a MAVLink autopilot's hold mode, a simulated vehicle brakes to rest), a
``no_plan_hold`` event is logged, the footer counts it (``no_plan_holds``) and the agent stops
at the next step (stop reason ``no_plan_hold``, BYE ``stopped`` to the peer). The row's
command columns show the command the vehicle holds with, as in the simulator.

``clock`` and ``sleep`` are the loop's time (a fake pair runs two agents in lock-step: the
equivalence test against ``simulate``). The run's counters are a :class:`RunStats`.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..config import Config
from ..record.stats import sample_stats
from ..roles import Role
from ..turn import AgentTurn, Reading, StopReason, TurnOutput
from ..world.vehicles import world_seed
from .admission import Decoder, expectation_for
from .codec import VERSION, Bye, DecodeError, Encoder, Hello, Kind, control_record
from .handshake import Handshake, HandshakeError, HandshakeOptions, Session, new_instance
from .log import LOG_FORMAT, JsonLinesLog, plan_record
from .transport import Transport

__all__ = ["LOG_FORMAT", "AgentRunner", "HandshakeError", "RunOptions", "RunStats",
           "config_digest"]


DECK_INGEST_CHUNK = 25
"""Deck samples fed to the predictor at once before step 0 (0.5 s at 50 Hz, about 4 ms of CPU):
the longest a wait before step 0 goes without answering the link or its vehicle."""


@dataclass
class RunOptions(HandshakeOptions):
    silence_timeout_s: float = 5.0
    """USV: stop when nothing arrived from the UAV for this long."""
    live_start_states: bool = False
    """The vehicles report their start states (MAVLink): ``initial.*`` leaves the digest."""


def config_digest(config: Config, algorithm: str, live_start_states: bool = False) -> bytes:
    """What both agents must agree on: everything but the comms, duration and seed (and the
    initial states, when the vehicles report their own) — and the world's seed (the sea is a
    function of it, so both processes must share it)."""
    skip = ("comms", "duration_s", "seed") + (("initial",) if live_start_states else ())
    data = {k: v for k, v in config.to_dict().items() if k not in skip}
    data["algorithm"] = algorithm
    data["world_seed"] = world_seed(config, config.world)  # both must see the same sea
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).digest()


def _percentiles(values) -> dict:
    return sample_stats(values, ("count", "median", "p99", "max", "mean"))


def _truth_fields(role: Role, vehicle) -> dict:
    """{"truth": the true state} for a simulated vehicle; {} for a real one."""
    true_state = getattr(vehicle, "true_state", None)
    if true_state is None:
        return {}
    return {"truth": role.truth_fields(true_state())}


_KIND_NAMES = {"TrajectoryMessage": "trajectory", "StateMessage": "state", "InputMessage": "input"}


@dataclass
class RunStats:
    """What one deployed run counted and timed (the footer's figures)."""

    latency_ms: list[float] = field(default_factory=list)
    """Send-to-arrival latency of every accepted data message."""
    age_ms: list[float] = field(default_factory=list)
    """Age of every accepted data message at the start of the step that used it."""
    compute_ms: list[float] = field(default_factory=list)
    message_bytes: dict[str, int] = field(default_factory=dict)
    overruns: int = 0
    skipped_steps: int = 0
    restarted_instances: set[int] = field(default_factory=set)
    tick_latency_ms: float | None = None
    """Largest latency of the current step's messages (the row's ``latency_ms``)."""

    def footer_fields(self) -> dict:
        return {"peer_restarts": len(self.restarted_instances),
                "overruns": self.overruns, "skipped_steps": self.skipped_steps,
                "compute_ms": _percentiles(self.compute_ms),
                "latency_ms": _percentiles(self.latency_ms),
                "age_at_use_ms": _percentiles(self.age_ms),
                "message_bytes": self.message_bytes}


class AgentRunner:
    """Runs one agent against its vehicle and the transport until it stops."""

    def __init__(self, role: Role | str, config: Config, algorithm: str, backend: str, agent,
                 vehicle, transport: Transport, log_path: str | Path,
                 options: RunOptions | None = None, guard=None, clock=time.monotonic,
                 meta: dict | None = None, key: bytes | None = None, observer=None,
                 sleep=time.sleep):
        role = Role.parse(role)
        self.role, self.config, self.algorithm, self.backend = role, config, algorithm, backend
        self.agent, self.vehicle, self.transport, self.guard = agent, vehicle, transport, guard
        self.turn = AgentTurn(role, config, agent, vehicle, guard)
        self.options = options or RunOptions()
        self.clock, self.sleep = clock, sleep
        self.Ts = config.sample_time
        self.instance = new_instance()
        # The leader's instance nonce is the session id (:mod:`.handshake`).
        self.encoder = Encoder(role, session=self.instance if role.leads else 0, key=key)
        self.decoder = Decoder(expectation_for(role, config, algorithm), key=key)
        self.log = JsonLinesLog(log_path)
        self.log.check_writable()
        self.meta = {**(meta or {}), "authenticated": key is not None}
        self.session: Session | None = None
        self.stats = RunStats()
        self.stop_reason: StopReason | None = None
        self.last_heard = self.peer_bye = self.started = None
        self.told_peer = False
        self.observer = observer
        self.deck_ingested = 0

# ------------------------------------------------------------------ start
    def handshake(self) -> Session:
        """Wait for the peer; lock the decoder and the encoder to the agreed session."""
        session = Handshake(self.role, config_digest(self.config, self.algorithm, self.options.live_start_states),
                            self.algorithm, self.transport, self.encoder, self.decoder,
                            self.instance, self.options, self._own_state, self.clock,
                            self._idle).run()
        self.encoder.session = session.session
        self.decoder.lock(session.session)
        self.agent.assume_other_state(session.peer_state)
        return session

    def _own_state(self):
        """This vehicle's start state, read for every HELLO/START; the wait is standby."""
        self.vehicle.standby()
        return self.vehicle.start_state()

    def _standby_until(self, t0: float) -> None:
        """The USV starts Δ after the START it got: its vehicle stays in standby till then."""
        while (remaining := t0 - self.clock()) > 0:
            self.vehicle.standby()
            self._idle(min(remaining, self.options.hello_period_s), t0)

    def _ingest_before_handshake(self) -> None:
        """The deck samples the vehicle can hand out before any start is agreed, all of them;
        the vehicle's standby every HELLO period meanwhile."""
        standby_at = self.clock()
        while taken := self.turn.ingest_deck(None, DECK_INGEST_CHUNK):
            self.deck_ingested += taken
            if self.clock() >= standby_at:
                self.vehicle.standby()
                standby_at = self.clock() + self.options.hello_period_s

    def _idle(self, seconds: float, t0: float | None = None) -> None:
        """A wait of ``seconds`` before step 0 (``t0`` once agreed): ingest deck samples a
        chunk at a time while the wait lasts (at least one chunk), then sleep what is left."""
        start = self.clock()
        while taken := self.turn.ingest_deck(None if t0 is None else self.clock() - t0,
                                             DECK_INGEST_CHUNK):
            self.deck_ingested += taken
            if self.clock() - start >= seconds:
                break
        self.sleep(max(seconds - (self.clock() - start), 0.0))

    def run(self) -> dict:
        """Handshake, loop, stop; returns the footer (also the log's last line)."""
        try:
            self._ingest_before_handshake()
            self.session = self.handshake()
            t0 = self.session.t0
            t0_wall = time.time() + (t0 - self.clock())
            self.log.open()
            self.log.write(self._header(t0_wall))
            self.last_heard = self.started = t0
            self._standby_until(t0)
            self._loop(t0, t0_wall)
        except HandshakeError as exc:
            self.stop_reason, self.told_peer = StopReason.HANDSHAKE_FAILED, exc.told_peer
            raise
        except KeyboardInterrupt:
            self.stop_reason = self.stop_reason or StopReason.INTERRUPTED
        finally:
            footer = self._finish()
        return footer

    def _header(self, t0_wall: float) -> dict:
        return {"type": "header", "format": LOG_FORMAT, "role": self.role,
                "algorithm": self.algorithm, "backend": self.backend,
                "config": self.config.to_dict(), "sample_time": self.Ts, "t0_unix": t0_wall,
                "options": asdict(self.options), "wire_version": VERSION,
                "session_id": f"{self.session.session:08x}", "instance": f"{self.instance:08x}",
                "peer_instance": f"{self.session.peer_instance:08x}",
                "peer_start_state": self.session.peer_state.tolist(), **self.meta}

    # ------------------------------------------------------------------ receive
    def _receive(self, step: int, tick_wall: float) -> tuple[list, int]:
        inbox, rejected = [], 0
        self.stats.tick_latency_ms = None
        for arrival, data in self.transport.receive():
            try:
                packet = self.decoder.decode(data, step)
            except DecodeError as exc:
                rejected += 1
                if exc.reason == "session":
                    self._other_session(step, exc.frame)
                continue
            self.last_heard = self.clock()
            if isinstance(packet.message, Bye):
                self.peer_bye = packet.message.reason
            if packet.is_data:
                self._note_data(packet, arrival, tick_wall)
                inbox.append(packet.message)
        return inbox, rejected

    def _note_data(self, packet, arrival: float, tick_wall: float) -> None:
        h, stats = packet.header, self.stats
        latency = (arrival - h.send_time) * 1e3
        stats.latency_ms.append(latency)
        stats.tick_latency_ms = max(latency, stats.tick_latency_ms or latency)
        stats.age_ms.append((tick_wall - h.send_time) * 1e3)
        stats.message_bytes[h.kind.name.lower()] = packet.size

    def _other_session(self, step: int, frame) -> None:
        """A HELLO of the peer from another instance: the peer process was restarted."""
        if frame is None or frame.header.kind != Kind.HELLO:
            return
        try:
            hello = control_record(frame)
        except DecodeError:
            return
        restarted = self.stats.restarted_instances
        if isinstance(hello, Hello) and hello.instance != self.session.peer_instance \
                and hello.instance not in restarted:
            restarted.add(hello.instance)
            self.log.event(step, "peer_restarted", instance=f"{hello.instance:08x}",
                           session=f"{frame.header.session:08x}")

    # ------------------------------------------------------------------ the loop
    def _sleep_until(self, target: float) -> None:
        while (remaining := target - self.clock()) > 0:
            self.sleep(min(remaining, 0.05))

    def _loop(self, t0: float, t0_wall: float) -> None:
        steps = int(round(self.config.duration_s / self.Ts))
        k = 0
        while k < steps:
            target = t0 + k * self.Ts
            self._sleep_until(target)
            tick = self.clock()
            inbox, rejected = self._receive(k, t0_wall + (tick - t0))
            reading = self.turn.read(k)
            row = {**self._state_row(reading), "rx": len(inbox), "rejected": rejected}
            if (reason := reading.stop or self._peer_stop(tick)) is not None:
                self.stop_reason = reason
                break
            turn = self.turn.act(reading, inbox)
            if turn.held:
                self.log.event(k, "no_plan_hold", reason=turn.held,
                               qp_failures=self.agent.counters().get("qp_failures"))
            row.update(turn.fields)
            row.update(self._send(k, turn))
            row.update(self._timing(k, tick, target))
            self.log.write(row)
            self._after_step(row, turn.plan)
            behind = int(math.floor((self.clock() - t0) / self.Ts))
            k_next = max(k + 1, behind)
            self.stats.skipped_steps += k_next - (k + 1)
            k = k_next
        else:
            self.stop_reason = StopReason.DURATION
            row = self._state_row(self.turn.read(k))
        self.log.write(row)  # the final state row (no command), as the simulator's last row
        self._after_step(row, None)

    def _state_row(self, reading: Reading) -> dict:
        """The row's time and the vehicle's reported (and, simulated, true) state."""
        if reading.note:
            self.log.event(reading.step, "implausible_touchdown", detail=reading.note)
        k = reading.step
        return {"type": "step", "t": k * self.Ts, "step": k,
                **self.role.state_fields(reading.measured),
                **_truth_fields(self.role, self.vehicle)}

    def _after_step(self, row: dict, plan) -> None:
        """The plan record of the row's step (when the agent emitted one), then the observer."""
        if plan is not None:
            self.log.write(plan_record(row["step"], *plan))
        if self.observer is not None:
            self.observer(row, plan)

    def _peer_stop(self, tick: float) -> StopReason | None:
        """The vehicle that does not land stops with its peer: on its BYE or its silence."""
        if self.role.lands:
            return None
        if self.peer_bye is not None:
            return StopReason.of_peer_bye(self.peer_bye)
        if tick - self.last_heard > self.options.silence_timeout_s:
            return StopReason.PEER_SILENT
        return None

    def _send(self, k: int, turn: TurnOutput) -> dict:
        """Encode and send the turn's outbox: the row's link fields."""
        tx = dropped = 0
        for message in turn.outbox:
            data = self.encoder.encode(message, sent_step=k)
            if self.transport.send(data, k):
                tx += 1
            else:
                dropped += 1
            self.stats.message_bytes.setdefault("sent_" + _KIND_NAMES[type(message).__name__],
                                                len(data))
        return {"tx": tx, "dropped": dropped}

    def _timing(self, k: int, tick: float, target: float) -> dict:
        done = self.clock()
        compute_ms = (done - tick) * 1e3
        overrun = done - target > self.Ts
        self.stats.overruns += overrun
        self.stats.compute_ms.append(compute_ms)
        faults = self.transport.faults
        return {f"{self.role}_ms": compute_ms, "late_ms": (tick - target) * 1e3,
                "overrun": int(overrun), "link_down": int(bool(faults and faults.in_window(k))),
                "latency_ms": self.stats.tick_latency_ms, "plan_age": k - self.turn.last_contact}

    # ------------------------------------------------------------------ stop
    def _say_bye(self, reason: StopReason) -> None:
        try:
            for _ in range(self.options.bye_repeats):
                self.transport.send_control(self.encoder.control(Bye(reason.bye)))
                self.sleep(0.01)
        except Exception:
            pass

    def footer(self, reason: StopReason) -> dict:
        return {"type": "footer", "stop_reason": reason,
                "agent": self.agent.counters(),
                "transport": asdict(self.transport.counters),
                "decoder": dict(self.decoder.counters),
                "replay_window_resyncs": self.decoder.window.resyncs,
                **self.stats.footer_fields(),
                "guard_steps": getattr(self.guard, "active_steps", 0),
                "no_plan_holds": self.turn.holds,
                "deck_samples_before_start": self.deck_ingested,
                "vehicle": self.vehicle.counters(),
                "wall_s": None if self.started is None else self.clock() - self.started}

    def _finish(self) -> dict:
        reason = self.stop_reason or StopReason.ERROR
        if not self.told_peer:
            self._say_bye(reason)
        try:
            self.turn.close()
            self.vehicle.close(reason)  # a MAVLink UAV lands after a touchdown, else holds
        finally:
            footer = self.footer(reason)
            if self.log.is_open:
                self.log.write(footer)
                self.log.close()
            self.transport.close()
        return footer

