"""A MAVLink-speaking simulated autopilot around the project's plant. It is not PX4.

It speaks the subset of PX4's offboard interface the agents use: HEARTBEAT at 1 Hz (PX4
custom modes), SET_MESSAGE_INTERVAL for LOCAL_POSITION_NED and ATTITUDE (4 Hz until asked),
SET_POSITION_TARGET_LOCAL_NED, DO_SET_MODE (OFFBOARD refused unless set-points have streamed
at more than 2 Hz for at least 1 s), NAV_LAND, and the offboard-loss failsafe (no set-point
for ``offboard_loss_s`` in OFFBOARD ──► AUTO.LOITER, like PX4's COM_OF_LOSS_T / COM_OBL_RC_ACT).
The vehicle starts armed and in flight in POSCTL at the config's initial state: the pilot has
taken off. Outside OFFBOARD it holds (decelerates to rest, keeps its altitude).

The boat rides the config's sea (``world.sea``): its LOCAL_POSITION_NED carries the heave of
its centre of motion (z, vz) and its ATTITUDE the roll and pitch with their rates, as a boat's
autopilot reports its IMU (calm water: zeros). Its messages are sampled at their requested
interval on its own clock — several per plant step when the interval is shorter than T_s
(a deck measured at 50 Hz), each stamped with its own ``time_boot_ms``.

Its world's clock (the sea, the wind, the sensors' streams) starts at its boot, unless
``sea_epoch`` (Unix seconds) is given: then the world is at t = now − epoch when it boots, so
two simulated autopilots given the same epoch ride one sea whenever each was started (a UAV
measuring its height above the pad the USV measures).
"""

from __future__ import annotations

import json
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from collections.abc import Callable

import numpy as np
from pymavlink import mavutil

from ..models import attitude_commands, usv
from ..config import Config
from ..measurement import usv_state
from ..plants import PLANTS, simulated_vehicle
from ..plants.base import hold_acceleration
from ..record.stats import sample_stats
from ..roles import Role
from ..world.vehicles import run_sea
from .frames import swap_enu_ned
from .link import (PX4_MAIN, PX4_SUB, MavlinkError, check_connection, open_connection,
                   px4_custom_mode, px4_mode_name)
from .setpoints import Setpoint, uav_command

mavlink = mavutil.mavlink
_MAV_TYPES = {Role.UAV: mavlink.MAV_TYPE_QUADROTOR, Role.USV: mavlink.MAV_TYPE_SURFACE_BOAT}
DEFAULT_INTERVAL_S = 0.25
LAND_SPEED_MPS = 0.5
RATE_STEP_S = 1e-6
"""Half-step (s) of the central difference for the deck's rates (the sea is smooth: the
difference's error is far below the float32 of a MAVLink field)."""


@dataclass
class SimStats:
    """What the simulated autopilot saw, written as JSON at exit."""

    setpoints: int = 0
    rejected: int = 0
    """Messages refused: unsigned or badly signed with signing on, or garbled."""
    latencies_ms: list = field(default_factory=list)
    events: list = field(default_factory=list)
    """(time since start (s), text): mode changes, refusals, failsafes."""

    def to_dict(self) -> dict:
        stats = (sample_stats(self.latencies_ms, ("median", "p99", "max"))
                 if self.latencies_ms else None)
        return {"setpoints": self.setpoints, "rejected": self.rejected, "latency_ms": stats,
                "events": self.events}


class SimAutopilot:
    """One vehicle (``uav`` or ``usv``) of the project's world behind a MAVLink connection."""

    def __init__(self, role: str, config: Config, connection: str,
                 offboard_loss_s: float = 1.0, clock: Callable[[], float] = time.monotonic,
                 signing_key: bytes | None = None, sea_epoch: float | None = None,
                 wall: Callable[[], float] = time.time):
        role = Role.parse(role)
        self.role, self.config, self.clock = role, config, clock
        self.world_steps = world_steps(config, sea_epoch, wall())
        """Steps of the world's clock at boot (the sea at world_steps · T_s)."""
        plant = PLANTS[role](config, steps=self.world_steps)
        self.vehicle = simulated_vehicle(role, config, plant)
        if not role.lands:  # its deck is in its telemetry, from the sea: no deck sensor to read
            self.vehicle.plant.deck_sensor = None
        self.usv_model = usv(config)
        """The boat's discretized model, inverted to follow velocity set-points."""
        self.sea = None if role.lands else run_sea(config, config.world)[0]
        """The boat's sea: its heave, roll and pitch in its telemetry."""
        check_connection(connection, "--mavlink ")
        try:
            self.master = open_connection(connection, signing_key,
                                          source_system=role.spec.mav_system,
                                          source_component=1)
        except (OSError, ValueError) as exc:
            raise MavlinkError(f"--mavlink {connection}: cannot open ({exc})") from None
        self.offboard_loss_s = offboard_loss_s
        self.mode = px4_custom_mode("POSCTL")
        self.intervals = {mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: DEFAULT_INTERVAL_S,
                          mavlink.MAVLINK_MSG_ID_ATTITUDE: DEFAULT_INTERVAL_S}
        self.next_send = dict.fromkeys(self.intervals, 0.0)
        self.setpoint: Setpoint | None = None
        self.setpoint_times: deque = deque(maxlen=64)
        self.stream_start: float | None = None
        self.stats = SimStats()
        self.boot = clock()
        self.command = np.zeros(role.nu)
        self.landed = False
        self.next_heartbeat = self.boot
        self.send_heartbeats = True
        """Tests turn this off to play an autopilot whose link died."""

    # ── the loop ──────────────────────────────────────────────────────────────────────────

    def run(self, duration_s: float, stop: Callable[[], bool] = lambda: False) -> SimStats:
        """Real time at T_s until ``duration_s``, touchdown after LAND, or ``stop()``.

        Between plant steps it waits on the link, so a set-point's receipt time (for the
        latency figure) is taken when it arrives; it acts from the next plant step (ZOH).
        """
        t_s = self.config.sample_time
        for step in range(int(round(duration_s / t_s))):
            self._receive_until(self.boot + step * t_s)
            self._heartbeat(self.clock())
            self.tick(step, self.clock())
            if self.landed or stop():
                break
        return self.stats

    def _receive_until(self, t: float) -> None:
        while (remaining := t - self.clock()) > 0:
            msg = self.master.recv_match(blocking=True, timeout=remaining)
            if msg is not None:
                self.handle(msg, self.clock())

    def _heartbeat(self, now: float) -> None:
        if now < self.next_heartbeat or not self.send_heartbeats:
            return
        self.master.mav.heartbeat_send(
            _MAV_TYPES[self.role],
            mavlink.MAV_AUTOPILOT_PX4, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            | mavlink.MAV_MODE_FLAG_SAFETY_ARMED, self.mode, mavlink.MAV_STATE_ACTIVE)
        self.next_heartbeat = now + 1.0

    def tick(self, step: int, now: float) -> None:
        while (msg := self.master.recv_match(blocking=False)) is not None:
            self.handle(msg, now)
        self._failsafe(now)
        self.command = self._command(step)
        self.vehicle.apply(step, self.command)
        self._telemetry(step, now)

    # ── messages ──────────────────────────────────────────────────────────────────────────

    def handle(self, msg, now: float) -> None:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            self.stats.rejected += 1
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            self._setpoint(msg, now)
        elif kind == "COMMAND_LONG":
            self._command_long(msg, now)

    def _setpoint(self, msg, now: float) -> None:
        if self.setpoint_times and now - self.setpoint_times[-1] > 0.5:
            self.stream_start = None  # a gap ends the stream PX4 counts
        self.stream_start = self.stream_start if self.stream_start is not None else now
        self.setpoint_times.append(now)
        self.setpoint = Setpoint(msg.type_mask, (msg.vx, msg.vy, msg.vz),
                                 (msg.afx, msg.afy, msg.afz))
        self.stats.setpoints += 1
        sent_ms = msg.time_boot_ms
        self.stats.latencies_ms.append(((now * 1000.0) - sent_ms) % 2**32)

    def streaming(self, now: float) -> bool:
        """PX4's offboard precondition: set-points at > 2 Hz for at least the last second."""
        recent = [t for t in self.setpoint_times if now - t <= 1.0]
        return (self.stream_start is not None and now - self.stream_start >= 1.0
                and len(recent) > 2 and now - self.setpoint_times[-1] <= 0.5)

    def _command_long(self, msg, now: float) -> None:
        result = mavlink.MAV_RESULT_ACCEPTED
        if msg.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            if int(msg.param1) in self.intervals:
                self.intervals[int(msg.param1)] = msg.param2 / 1e6
            else:
                result = mavlink.MAV_RESULT_UNSUPPORTED
        elif msg.command == mavlink.MAV_CMD_DO_SET_MODE:
            result = self._set_mode(int(msg.param2), int(msg.param3), now)
        elif msg.command == mavlink.MAV_CMD_NAV_LAND:
            self._enter(px4_custom_mode("AUTO", "LAND"), "LAND commanded", now)
        else:
            result = mavlink.MAV_RESULT_UNSUPPORTED
        self.master.mav.command_ack_send(msg.command, result)

    def _set_mode(self, main: int, sub: int, now: float) -> int:
        if main == PX4_MAIN["OFFBOARD"] and not self.streaming(now):
            self._event(now, "OFFBOARD refused: no set-point stream (> 2 Hz for 1 s) before it")
            return mavlink.MAV_RESULT_TEMPORARILY_REJECTED
        if main not in PX4_MAIN.values() or (main == PX4_MAIN["AUTO"] and sub not in PX4_SUB.values()):
            return mavlink.MAV_RESULT_UNSUPPORTED
        self._enter((main << 16) | (sub << 24 if main == PX4_MAIN["AUTO"] else 0), "mode set", now)
        return mavlink.MAV_RESULT_ACCEPTED

    def _enter(self, mode: int, why: str, now: float) -> None:
        if mode != self.mode:
            self._event(now, f"{px4_mode_name(self.mode)} -> {px4_mode_name(mode)} ({why})")
        self.mode = mode

    def _event(self, now: float, text: str) -> None:
        self.stats.events.append([round(now - self.boot, 3), text])

    def _failsafe(self, now: float) -> None:
        if self.mode == px4_custom_mode("OFFBOARD") and (
                not self.setpoint_times or now - self.setpoint_times[-1] > self.offboard_loss_s):
            self._enter(px4_custom_mode("AUTO", "LOITER"),
                        f"failsafe: no set-point for {self.offboard_loss_s:g} s", now)

    # ── what the vehicle does ────────────────────────────────────────────────────────────

    def _state(self, step: int):
        state = self.vehicle.read_state(step)
        # The USV's x_b (its deck goes out as heave and attitude: _send_boat).
        return state if self.role.lands else usv_state(state)

    def _command(self, step: int) -> np.ndarray:
        state = self._state(step)
        if self.role.lands:
            x_h, x_v = state.x_h, state.x_v
            if self.mode == px4_custom_mode("OFFBOARD") and self.setpoint is not None:
                v = self.config.uav.vertical
                return uav_command(self.setpoint, x_v[1], v.tau_w, v.k_w)
            hold = hold_acceleration(x_h[2:4], self.config.uav.max_acceleration)  # outside OFFBOARD
            landing = self.mode == px4_custom_mode("AUTO", "LAND")
            if landing and x_v[0] <= self.config.landing_tolerance_m:
                self.landed = True
            return np.array([*hold, -LAND_SPEED_MPS if landing else 0.0])
        return self._usv_command(state)

    def _usv_command(self, x_b: np.ndarray) -> np.ndarray:
        limit = self.config.usv.max_acceleration
        if self.mode == px4_custom_mode("OFFBOARD") and self.setpoint is not None:
            # Velocity set-point ──► the acceleration that reaches it in one step (model inverse).
            target = swap_enu_ned(self.setpoint.velocity[:2])
            b = self.usv_model
            a_vv, b_vv = np.diag(b.A)[2:4], np.diag(b.B[2:4, :])
            return np.clip((target - a_vv * x_b[2:4]) / b_vv, -limit, limit)
        return hold_acceleration(x_b[2:4], limit)

    def _telemetry(self, step: int, now: float) -> None:
        state = self._state(step)
        if not self.role.lands:
            self._usv_telemetry(state, now)
            return
        t_ms = int((now - self.boot) * 1000)
        for message_id, interval in self.intervals.items():
            if interval <= 0 or now < self.next_send[message_id]:
                continue
            self.next_send[message_id] = now + interval
            if message_id == mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
                # Its height above the pad, as the UAV's world measures it.
                p = swap_enu_ned([state.x_h[0], state.x_h[1], state.x_v[0]])
                v = swap_enu_ned([state.x_h[2], state.x_h[3], state.x_v[1]])
                self.master.mav.local_position_ned_send(t_ms, *p, *v)
            else:  # the quadrotor tilts to accelerate
                roll, pitch = attitude_commands(self.command[:2], self.command[2], state.x_v[1],
                                                self.config.uav.vertical)
                self.master.mav.attitude_send(t_ms, roll, pitch, 0.0, 0.0, 0.0, 0.0)

    def _usv_telemetry(self, x_b: np.ndarray, now: float) -> None:
        """Every sample due by ``now`` (none backlogged after a stall), at its own instant."""
        for message_id, interval in self.intervals.items():
            if interval <= 0:
                continue
            due = max(self.next_send[message_id], now - self.config.sample_time, self.boot)
            while due <= now:
                t_ms = int(round((due - self.boot) * 1000))
                sea_t = self.world_steps * self.config.sample_time + t_ms / 1000.0
                self._send_boat(message_id, t_ms, x_b, sea_t)  # at its stamp's instant
                due += interval
            self.next_send[message_id] = due

    def _send_boat(self, message_id: int, t_ms: int, x_b: np.ndarray, t: float) -> None:
        """The boat's position (its heave as z) or attitude at sea time ``t``."""
        deck = self.sea.deck(t + RATE_STEP_S * np.array([-1.0, 0.0, 1.0]))
        heave, roll, pitch = (np.asarray(v, float) for v in (deck.heave, deck.roll, deck.pitch))
        if message_id == mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
            p = swap_enu_ned([x_b[0], x_b[1], heave[1]])
            v = swap_enu_ned([x_b[2], x_b[3], _rate(heave)])
            self.master.mav.local_position_ned_send(t_ms, *p, *v)
        else:  # body FRD: roll lifts the left side, pitch raises the bow (θ_b is bow-down)
            self.master.mav.attitude_send(t_ms, roll[1], -pitch[1], 0.0, _rate(roll),
                                          -_rate(pitch), 0.0)

    def write_stats(self, path: str | Path) -> None:
        path = Path(path)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(json.dumps(self.stats.to_dict(), indent=1) + "\n")
        tmp.replace(path)

    def close(self) -> None:
        self.master.close()


def _rate(values: np.ndarray) -> float:
    """d/dt at the middle of three values RATE_STEP_S apart."""
    return float((values[2] - values[0]) / (2 * RATE_STEP_S))


def world_steps(config: Config, sea_epoch: float | None, now: float) -> int:
    """Steps of the world's clock at ``now`` (Unix s) for a world started at ``sea_epoch``
    (None: now, step 0)."""
    if sea_epoch is None:
        return 0
    if not (np.isfinite(sea_epoch) and 0.0 <= now - sea_epoch <= 86_400.0):
        raise MavlinkError(f"--sea-epoch: must be a Unix time within the last day, got "
                           f"{sea_epoch}")
    return int(round((now - sea_epoch) / config.sample_time))
