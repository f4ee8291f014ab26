"""The real-time loop of one deployed agent (UAV or USV), with its log.

Per step k, at wall time t0 + k·T_s: drain and decode what arrived, read the vehicle state,
run the same agent ``step`` as the simulator, apply the command, send the outbox, and log.
A step whose work ends later than T_s after its start time is an overrun (counted, logged);
ticks that have already passed are skipped (the vehicle holds its command through them), so
the iteration index always means the same instant on both agents.

Start: a handshake. Both agents send HELLO (config digest, algorithm) every 0.1 s; the UAV,
on a matching HELLO, sends START ("begin in Δ s") until then, and the USV starts Δ after
receiving it; no clock synchronization is needed. Nothing heard within the start timeout is
an error. Stop: the UAV stops when it has landed (or at duration_s) and says BYE; the USV
stops on BYE, at duration_s, or when the UAV has been silent for the silence timeout.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..config import Config
from ..errors import DmpcError
from ..record.columns import (uav_command_fields, uav_state_fields, usv_command_fields,
                              usv_state_fields)
from ..record.stats import sample_stats
from .codec import Bye, Decoder, Encoder, Hello, Kind, Start, expectation_for, message_size

LOG_FORMAT = "dmpc-agent-log/1"


class HandshakeError(DmpcError):
    """The peer was not heard, or runs another configuration or algorithm."""


@dataclass
class RunOptions:
    start_timeout_s: float = 30.0
    """Give up when the peer is not heard within this long."""
    silence_timeout_s: float = 5.0
    """USV: stop when nothing arrived from the UAV for this long."""
    start_delay_s: float = 0.5
    """UAV: start this long after the handshake completes."""
    hello_period_s: float = 0.1
    bye_repeats: int = 3


def config_digest(config: Config, algorithm: str) -> bytes:
    """What both agents must agree on: everything but the comms, duration and seed."""
    data = {k: v for k, v in config.to_dict().items() if k not in ("comms", "duration_s", "seed")}
    data["algorithm"] = algorithm
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).digest()


def _percentiles(values) -> dict:
    return sample_stats(values, ("count", "median", "p99", "max", "mean"))


def _jsonable(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, bytes):
        return value.hex()
    raise TypeError(f"{type(value).__name__} is not JSON serializable")


class JsonLinesLog:
    """One JSON object per line, flushed per line: readable even if the process is killed."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.file = self.path.open("w")

    def write(self, record: dict) -> None:
        self.file.write(json.dumps(record, default=_jsonable, allow_nan=True) + "\n")
        self.file.flush()

    def close(self) -> None:
        self.file.close()


def _state_fields(role: str, measured) -> dict:
    if role == "uav":
        return uav_state_fields(measured.x_h, measured.x_v)
    return usv_state_fields(measured)


def _command_fields(role: str, out) -> dict:
    if role == "uav":
        return uav_command_fields(out.command, out.attitude)
    return usv_command_fields(out.command)


class AgentRunner:
    """Runs one agent against its vehicle and the transport until it stops."""

    def __init__(self, role: str, config: Config, algorithm: str, backend: str, agent,
                 vehicle, transport, log_path: str | Path, options: RunOptions | None = None,
                 guard=None, clock=time.monotonic, meta: dict | None = None):
        self.role, self.config, self.algorithm, self.backend = role, config, algorithm, backend
        self.agent, self.vehicle, self.transport, self.guard = agent, vehicle, transport, guard
        self.options = options or RunOptions()
        self.clock = clock
        self.Ts = config.sample_time
        self.encoder = Encoder(role)
        self.decoder = Decoder(expectation_for(role, config, algorithm))
        self.log = JsonLinesLog(log_path)
        self.meta = meta or {}
        self.latency_ms: list[float] = []
        self.age_ms: list[float] = []
        self.compute_ms: list[float] = []
        self.sizes: dict[str, int] = {}
        self.overruns = 0
        self.skipped_steps = 0
        self.last_contact_step = 0
        self.last_heard = None
        self.stop_reason = None
        self.peer_bye = None
        self.started = None
        self.tick_latency_ms = None

    # ------------------------------------------------------------------ handshake
    def handshake(self) -> float:
        """Wait for the peer; the loop's t0 (this process's monotonic clock)."""
        digest = config_digest(self.config, self.algorithm)
        hello = self.encoder.control(Hello(digest, self.algorithm))
        give_up = self.clock() + self.options.start_timeout_s
        t0 = None
        next_send = 0.0
        while True:
            now = self.clock()
            if t0 is not None and now >= t0:
                return t0
            if t0 is None and now > give_up:
                raise HandshakeError(f"no {self.transport.peer.upper()} agent heard within "
                                     f"{self.options.start_timeout_s:g} s (check --peer/--listen)")
            if now >= next_send:
                if t0 is None:
                    self.transport.send_control(hello)
                else:  # the UAV repeats START with the remaining delay until t0
                    self.transport.send_control(self.encoder.control(Start(t0 - now)))
                next_send = now + self.options.hello_period_s
            for _, data in self.transport.receive():
                packet = self.decoder.accept(data)
                if packet is None:
                    continue
                if isinstance(packet.message, Hello):
                    if packet.message.algorithm != self.algorithm:
                        raise HandshakeError(f"the {self.transport.peer.upper()} agent runs "
                                             f"{packet.message.algorithm}, this one "
                                             f"{self.algorithm}")
                    if packet.message.config_digest != digest[:len(packet.message.config_digest)]:
                        raise HandshakeError(f"the {self.transport.peer.upper()} agent runs "
                                             "another configuration (vehicles, costs, safety, "
                                             "horizons or initial states differ)")
                    if self.role == "uav" and t0 is None:
                        t0 = self.clock() + self.options.start_delay_s
                        next_send = 0.0
                elif isinstance(packet.message, Start) and self.role == "usv":
                    return self.clock() + packet.message.delay_s
            time.sleep(0.005)

    # ------------------------------------------------------------------ the loop
    def _receive(self, step: int, tick_wall: float) -> tuple[list, int]:
        inbox, rejected = [], 0
        self.tick_latency_ms = None
        for arrival, data in self.transport.receive():
            packet = self.decoder.accept(data, step)
            if packet is None:
                rejected += 1
                continue
            self.last_heard = self.clock()
            if isinstance(packet.message, Bye):
                self.peer_bye = packet.message.reason
            if not packet.is_data:
                continue
            latency = (arrival - packet.send_time) * 1e3
            self.latency_ms.append(latency)
            self.tick_latency_ms = max(latency, self.tick_latency_ms or latency)
            self.age_ms.append((tick_wall - packet.send_time) * 1e3)
            self.sizes[packet.kind.name.lower()] = packet.size
            self.last_contact_step = max(self.last_contact_step, packet.iteration)
            inbox.append(packet.message)
        return inbox, rejected

    def _landed(self, measured) -> bool:
        return self.role == "uav" and measured.x_v[0] <= self.config.landing_tolerance_m

    def _header(self, t0_wall: float) -> dict:
        return {"type": "header", "format": LOG_FORMAT, "role": self.role,
                "algorithm": self.algorithm, "backend": self.backend,
                "config": self.config.to_dict(), "sample_time": self.Ts, "t0_unix": t0_wall,
                "options": asdict(self.options), **self.meta}

    def run(self) -> dict:
        """Handshake, loop, stop; returns the footer (also the log's last line)."""
        try:
            t0 = self.handshake()
            t0_wall = time.time() + (t0 - self.clock())
            self.log.write(self._header(t0_wall))
            self.last_heard = t0
            self.started = t0
            self._loop(t0, t0_wall)
        except KeyboardInterrupt:
            self.stop_reason = self.stop_reason or "interrupted"
        finally:
            footer = self._finish()
        return footer

    def _sleep_until(self, target: float) -> None:
        while (remaining := target - self.clock()) > 0:
            time.sleep(min(remaining, 0.05))

    def _loop(self, t0: float, t0_wall: float) -> None:
        steps = int(round(self.config.duration_s / self.Ts))
        silence = self.options.silence_timeout_s
        k = 0
        while k < steps:
            target = t0 + k * self.Ts
            self._sleep_until(target)
            tick = self.clock()
            inbox, rejected = self._receive(k, t0_wall + (tick - t0))
            measured = self.vehicle.read_state(k)
            row = {"type": "step", "t": k * self.Ts, "step": k, **_state_fields(self.role, measured),
                   "rx": len(inbox), "rejected": rejected}
            if self.role == "usv" and self.peer_bye is not None:
                self.stop_reason = f"uav_{self.peer_bye}"
                break
            if self.role == "usv" and tick - self.last_heard > silence:
                self.stop_reason = "uav_silent"
                break
            if self._landed(measured):
                self.stop_reason = "landed"
                break
            out = self.agent.step(k, measured, inbox)
            guarded = False
            if self.guard is not None:
                out, guarded = self.guard(k, measured, out, self.last_contact_step)
            self.vehicle.apply(k, out.command)
            tx = dropped = 0
            for message in out.outbox:
                data = self.encoder.encode(message)
                if self.transport.send(data, k):
                    tx += 1
                else:
                    dropped += 1
                self.sizes.setdefault("sent_" + self._kind_name(message), len(data))
            done = self.clock()
            compute_ms = (done - tick) * 1e3
            overrun = done - target > self.Ts
            self.overruns += overrun
            self.compute_ms.append(compute_ms)
            faults = self.transport.faults
            row.update(_command_fields(self.role, out))
            row.update({f"{self.role}_ms": compute_ms, "late_ms": (tick - target) * 1e3,
                        "overrun": int(overrun),
                        "link_down": int(bool(faults and faults.in_window(k))),
                        "tx": tx, "dropped": dropped, "latency_ms": self.tick_latency_ms,
                        "plan_age": k - self.last_contact_step})
            if self.role == "uav":
                row["guard"] = int(guarded)
            self.log.write(row)
            behind = int(math.floor((self.clock() - t0) / self.Ts))
            k_next = max(k + 1, behind)
            self.skipped_steps += k_next - (k + 1)
            k = k_next
        else:
            self.stop_reason = "duration"
            measured = self.vehicle.read_state(k)
            row = {"type": "step", "t": k * self.Ts, "step": k, **_state_fields(self.role, measured)}
        self.log.write(row)  # the final state row (no command), as the simulator's last row

    @staticmethod
    def _kind_name(message) -> str:
        return {"TrajectoryMessage": "trajectory", "StateMessage": "state",
                "InputMessage": "input"}[type(message).__name__]

    def _finish(self) -> dict:
        reason = self.stop_reason or "error"
        bye = {"landed": "landed", "duration": "duration"}.get(reason, "stopped")
        try:
            for _ in range(self.options.bye_repeats):
                self.transport.send_control(self.encoder.control(Bye(bye)))
                time.sleep(0.01)
        except Exception:  # noqa: BLE001 (the session may already be gone)
            pass
        try:
            self.agent.close()
        finally:
            footer = {"type": "footer", "stop_reason": reason,
                      "agent": self.agent.counters(),
                      "transport": asdict(self.transport.counters),
                      "decoder": dict(self.decoder.counters),
                      "overruns": self.overruns, "skipped_steps": self.skipped_steps,
                      "compute_ms": _percentiles(self.compute_ms),
                      "latency_ms": _percentiles(self.latency_ms),
                      "age_at_use_ms": _percentiles(self.age_ms),
                      "message_bytes": self.sizes,
                      "guard_steps": getattr(self.guard, "active_steps", 0),
                      "wall_s": None if self.started is None else self.clock() - self.started}
            if not self.log.file.closed:
                self.log.write(footer)
                self.log.close()
            self.transport.close()
        return footer


def expected_message_bytes(config: Config, algorithm: str) -> dict:
    """Bytes per data message of each direction under ``algorithm`` (float64 payload)."""
    if algorithm == "centralized":
        return {"usv_to_uav": message_size(Kind.STATE, 0, 4), "uav_to_usv": message_size(Kind.INPUT, 0, 2)}
    N = config.plan_horizon(algorithm)
    size = message_size(Kind.TRAJECTORY, N, 4)
    return {"usv_to_uav": size, "uav_to_usv": size}
