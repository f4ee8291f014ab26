"""The real-time loop of one deployed agent (UAV or USV).

Per step k, at wall time t0 + k·T_s: drain and decode what arrived, read the vehicle state,
run the same agent ``step`` as the simulator, apply the command, send the outbox, and log.
A step whose work ends later than T_s after its start time is an overrun (counted, logged);
ticks that have already passed are skipped (the vehicle holds its command through them), so
the iteration index always means the same instant on both agents.

Start: :mod:`.handshake` (nothing heard within the start timeout is an error). Stop: the
UAV stops when it has landed (or at duration_s) and says BYE; the USV stops on BYE, at
duration_s, or when the UAV has been silent for the silence timeout. Log: :mod:`.log` (each
step's row, and the agent's own plan whenever its step emitted one). ``observer``: called
with (row, plan or None) after each logged row (``agent --foxglove``; it must not block).

Start states: each agent assumes the other where the other's vehicle said it was in the
handshake (:mod:`.handshake`), logged as ``peer_start_state`` in the header.

No plan left: when a solve behind the command failed and the last good plan is used up
(``StepOutput.no_plan``), the command is not applied: the vehicle is told to hold
(``Vehicle.hold``; a MAVLink autopilot's hold mode, a simulated vehicle brakes to rest), a
``no_plan_hold`` event is logged, the footer counts it (``no_plan_holds``) and the agent stops
at the next step (stop reason ``no_plan_hold``, BYE ``stopped`` to the peer).
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from ..config import Config
from ..plans import own_plan
from ..record.columns import (uav_command_fields, uav_state_fields, uav_truth_fields,
                              usv_command_fields, usv_state_fields, usv_truth_fields)
from ..record.stats import sample_stats
from ..world.vehicles import world_seed
from .admission import Decoder, expectation_for
from .codec import VERSION, Bye, DecodeError, Encoder, Hello, Kind, control_record
from .handshake import Handshake, HandshakeError, HandshakeOptions, Session, new_instance
from .log import LOG_FORMAT, JsonLinesLog, plan_record

__all__ = ["LOG_FORMAT", "AgentRunner", "HandshakeError", "RunOptions", "config_digest"]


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


def _state_fields(role: str, measured) -> dict:
    if role == "uav":
        return uav_state_fields(measured.x_h, measured.x_v)
    return usv_state_fields(measured)


def _truth_fields(role: str, vehicle) -> dict:
    """{"truth": the true state} for a simulated vehicle; {} for a real one."""
    true_state = getattr(vehicle, "true_state", None)
    if true_state is None:
        return {}
    fields = uav_truth_fields if role == "uav" else usv_truth_fields
    return {"truth": fields(true_state())}


def _command_fields(role: str, out) -> dict:
    if role == "uav":
        return uav_command_fields(out.command, out.attitude)
    return usv_command_fields(out.command)


_KIND_NAMES = {"TrajectoryMessage": "trajectory", "StateMessage": "state", "InputMessage": "input"}


class AgentRunner:
    """Runs one agent against its vehicle and the transport until it stops."""

    def __init__(self, role: str, config: Config, algorithm: str, backend: str, agent,
                 vehicle, transport, log_path: str | Path, options: RunOptions | None = None,
                 guard=None, clock=time.monotonic, meta: dict | None = None,
                 key: bytes | None = None, observer=None):
        self.role, self.config, self.algorithm, self.backend = role, config, algorithm, backend
        self.agent, self.vehicle, self.transport, self.guard = agent, vehicle, transport, guard
        self.options = options or RunOptions()
        self.clock = clock
        self.Ts = config.sample_time
        self.instance = new_instance()
        self.encoder = Encoder(role, session=self.instance if role == "uav" else 0, key=key)
        self.decoder = Decoder(expectation_for(role, config, algorithm), key=key)
        self.log = JsonLinesLog(log_path)
        self.log.check_writable()
        self.meta = {**(meta or {}), "authenticated": key is not None}
        self.session: Session | None = None
        self.latency_ms: list[float] = []
        self.age_ms: list[float] = []
        self.compute_ms: list[float] = []
        self.sizes: dict[str, int] = {}
        self.overruns = self.skipped_steps = self.last_contact_step = 0
        self.restarted_instances: set[int] = set()
        self.last_heard = self.stop_reason = self.peer_bye = self.started = None
        self.tick_latency_ms = None
        self.told_peer = False
        self.observer = observer
        self.plan: tuple | None = None
        """(start step, points) of the plan this step's agent emitted (plans.own_plan)."""
        self.no_plan_holds = 0

    # ------------------------------------------------------------------ start
    def handshake(self) -> Session:
        """Wait for the peer; lock the decoder and the encoder to the agreed session."""
        session = Handshake(self.role, config_digest(self.config, self.algorithm, self.options.live_start_states),
                            self.algorithm, self.transport, self.encoder, self.decoder,
                            self.instance, self.options, self._own_state, self.clock).run()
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
            time.sleep(min(remaining, self.options.hello_period_s))

    def run(self) -> dict:
        """Handshake, loop, stop; returns the footer (also the log's last line)."""
        try:
            self.session = self.handshake()
            t0 = self.session.t0
            t0_wall = time.time() + (t0 - self.clock())
            self.log.open()
            self.log.write(self._header(t0_wall))
            self.last_heard = self.started = t0
            self._standby_until(t0)
            self._loop(t0, t0_wall)
        except HandshakeError as exc:
            self.stop_reason, self.told_peer = "handshake_failed", exc.told_peer
            raise
        except KeyboardInterrupt:
            self.stop_reason = self.stop_reason or "interrupted"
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
        self.tick_latency_ms = None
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
        h = packet.header
        latency = (arrival - h.send_time) * 1e3
        self.latency_ms.append(latency)
        self.tick_latency_ms = max(latency, self.tick_latency_ms or latency)
        self.age_ms.append((tick_wall - h.send_time) * 1e3)
        self.sizes[h.kind.name.lower()] = packet.size
        # The guard measures the age of contact from the send step, not the plan's start.
        self.last_contact_step = max(self.last_contact_step, h.sent_step)

    def _other_session(self, step: int, frame) -> None:
        """A HELLO of the peer from another instance: the peer process was restarted."""
        if frame is None or frame.header.kind != Kind.HELLO:
            return
        try:
            hello = control_record(frame)
        except DecodeError:
            return
        if isinstance(hello, Hello) and hello.instance != self.session.peer_instance \
                and hello.instance not in self.restarted_instances:
            self.restarted_instances.add(hello.instance)
            self.log.event(step, "peer_restarted", instance=f"{hello.instance:08x}",
                           session=f"{frame.header.session:08x}")

    # ------------------------------------------------------------------ the loop
    def _sleep_until(self, target: float) -> None:
        while (remaining := target - self.clock()) > 0:
            time.sleep(min(remaining, 0.05))

    def _loop(self, t0: float, t0_wall: float) -> None:
        steps = int(round(self.config.duration_s / self.Ts))
        k = 0
        while k < steps:
            target = t0 + k * self.Ts
            self._sleep_until(target)
            tick = self.clock()
            inbox, rejected = self._receive(k, t0_wall + (tick - t0))
            measured = self.vehicle.read_state(k)
            row = {"type": "step", "t": k * self.Ts, "step": k,
                   **_state_fields(self.role, measured), **_truth_fields(self.role, self.vehicle),
                   "rx": len(inbox), "rejected": rejected}
            if (reason := self._stop_reason(tick, measured)) is not None:
                self.stop_reason = reason
                break
            row.update(self._act(k, measured, inbox))
            row.update(self._timing(k, tick, target))
            self.log.write(row)
            self._after_step(k, row)
            behind = int(math.floor((self.clock() - t0) / self.Ts))
            k_next = max(k + 1, behind)
            self.skipped_steps += k_next - (k + 1)
            k = k_next
        else:
            self.stop_reason = "duration"
            measured = self.vehicle.read_state(k)
            row = {"type": "step", "t": k * self.Ts, "step": k,
                   **_state_fields(self.role, measured), **_truth_fields(self.role, self.vehicle)}
        self.log.write(row)  # the final state row (no command), as the simulator's last row
        self._after_step(k, row)

    def _after_step(self, k: int, row: dict) -> None:
        """The plan record of step k (when the agent emitted one), then the observer."""
        plan, self.plan = self.plan, None
        if plan is not None:
            self.log.write(plan_record(k, *plan))
        if self.observer is not None:
            self.observer(row, plan)

    def _stop_reason(self, tick: float, measured) -> str | None:
        if self.no_plan_holds:
            return "no_plan_hold"
        if self.role == "usv" and self.peer_bye is not None:
            return f"uav_{self.peer_bye}"
        if self.role == "usv" and tick - self.last_heard > self.options.silence_timeout_s:
            return "uav_silent"
        if self.role == "uav" and measured.x_v[0] <= self.config.landing_tolerance_m:
            return "landed"
        return None

    def _act(self, k: int, measured, inbox: list) -> dict:
        """Agent step, guard, command, outbox: the row's command and link fields."""
        out = self.agent.step(k, measured, inbox)
        guarded = False
        if self.guard is not None:
            out, guarded = self.guard(k, measured, out, self.last_contact_step)
        self.plan = own_plan(out.outbox, out.info)
        if out.no_plan:
            self._hold(k)
        else:
            self.vehicle.apply(k, out.command)
        tx = dropped = 0
        for message in out.outbox:
            data = self.encoder.encode(message, sent_step=k)
            if self.transport.send(data, k):
                tx += 1
            else:
                dropped += 1
            self.sizes.setdefault("sent_" + _KIND_NAMES[type(message).__name__], len(data))
        fields = {**_command_fields(self.role, out), "tx": tx, "dropped": dropped}
        if self.role == "uav":
            fields["guard"] = int(guarded)
        if out.no_plan:
            fields["no_plan"] = 1  # the command above was not applied: the vehicle holds
        return fields

    def _hold(self, k: int) -> None:
        """No plan left: the vehicle holds instead of applying the fallback command."""
        reason = f"solve failed at step {k} with no plan left"
        self.vehicle.hold(reason)
        self.no_plan_holds += 1
        self.log.event(k, "no_plan_hold", reason=reason,
                       qp_failures=self.agent.counters().get("qp_failures"))

    def _timing(self, k: int, tick: float, target: float) -> dict:
        done = self.clock()
        compute_ms = (done - tick) * 1e3
        overrun = done - target > self.Ts
        self.overruns += overrun
        self.compute_ms.append(compute_ms)
        faults = self.transport.faults
        return {f"{self.role}_ms": compute_ms, "late_ms": (tick - target) * 1e3,
                "overrun": int(overrun), "link_down": int(bool(faults and faults.in_window(k))),
                "latency_ms": self.tick_latency_ms, "plan_age": k - self.last_contact_step}

    # ------------------------------------------------------------------ stop
    def _say_bye(self, reason: str) -> None:
        bye = {"landed": "landed", "duration": "duration"}.get(reason, "stopped")
        try:
            for _ in range(self.options.bye_repeats):
                self.transport.send_control(self.encoder.control(Bye(bye)))
                time.sleep(0.01)
        except Exception:
            pass

    def footer(self, reason: str) -> dict:
        return {"type": "footer", "stop_reason": reason,
                "agent": self.agent.counters(),
                "transport": asdict(self.transport.counters),
                "decoder": dict(self.decoder.counters),
                "replay_window_resyncs": self.decoder.window.resyncs,
                "peer_restarts": len(self.restarted_instances),
                "overruns": self.overruns, "skipped_steps": self.skipped_steps,
                "compute_ms": _percentiles(self.compute_ms),
                "latency_ms": _percentiles(self.latency_ms),
                "age_at_use_ms": _percentiles(self.age_ms),
                "message_bytes": self.sizes,
                "guard_steps": getattr(self.guard, "active_steps", 0),
                "no_plan_holds": self.no_plan_holds,
                "vehicle": self.vehicle.counters(),
                "wall_s": None if self.started is None else self.clock() - self.started}

    def _finish(self) -> dict:
        reason = self.stop_reason or "error"
        if not self.told_peer:
            self._say_bye(reason)
        try:
            self.agent.close()
            self.vehicle.close(reason)  # a MAVLink UAV lands after a touchdown, else holds
        finally:
            footer = self.footer(reason)
            if self.log.is_open:
                self.log.write(footer)
                self.log.close()
            self.transport.close()
        return footer

