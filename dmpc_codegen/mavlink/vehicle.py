"""The deployed agents' :class:`Vehicle` on a MAVLink autopilot (PX4 or ArduPilot).

Per control step: ``read_state`` drains the link and returns the latest LOCAL_POSITION_NED in
the project's ENU frame; ``apply`` streams one SET_POSITION_TARGET_LOCAL_NED. The agent takes
over in flight: after set-points have streamed for ``engage_after_s`` (PX4 needs > 2 Hz for
≥ 1 s) it requests OFFBOARD (PX4) or GUIDED (ArduPilot), again every second until the
autopilot reports it. ``close(reason)`` ends the agent's flight: the UAV commands LAND after a
touchdown (stop reason ``landed`` and its own fresh fix on the pad), else — and the USV always
— the autopilot's hold; the set-points stop.

Fail-safe: stale position data, a lost autopilot heartbeat or ``hold(reason)`` (a failed
solve with no plan left) stop the MPC set-points for good and command the autopilot's hold
(PX4 AUTO.LOITER; ArduCopter BRAKE; ArduPilot Rover HOLD) — logged in ``events`` and counted.

A USV with ``landing.deck: predicted`` also measures its deck: its autopilot's ATTITUDE and
LOCAL_POSITION_NED, at the deck sensor's rate (``world.sensors.deck.rate_hz``), become deck
samples at the pad (:mod:`.deck`), delivered in its :class:`USVMeasurement` from step 0 on.

Height above the pad: a downward DISTANCE_SENSOR when one reports (fresh within
``stale_s``), else the UAV's altitude over the shared local origin minus ``deck_height_m``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..config import Config
from ..estimation.deck import history_needed_s
from ..measurement import UAVMeasurement, USVMeasurement
from ..models import usv as usv_model
from ..plants import StopReason
from ..roles import Role
from .deck import AutopilotDeck
from .frames import swap_enu_ned
from .link import (ARDUCOPTER, ARDUROVER, VEHICLE_TYPES, MavlinkError, MavlinkLink, mavlink,
                   px4_custom_mode, px4_mode_name)
from .plausibility import ContinuityGate, count_rejection, format_values, plausible_range_m
from .setpoints import uav_setpoint, usv_setpoint

DOWNWARD = mavlink.MAV_SENSOR_ROTATION_PITCH_270


@dataclass
class MavlinkOptions:
    heartbeat_timeout_s: float = 3.0
    """Autopilot heartbeat older than this: fail safe."""
    stale_s: float = 0.5
    """LOCAL_POSITION_NED older than this: fail safe (and rangefinder readings ignored)."""
    start_timeout_s: float = 30.0
    """Give up when no HEARTBEAT and position arrive within this long."""
    engage_after_s: float = 1.0
    """Stream set-points this long before requesting OFFBOARD / GUIDED."""
    deck_height_m: float = 0.0
    """Height of the landing pad over the shared local origin (when no rangefinder)."""
    origin: tuple[float, float, float] | None = None
    """(lat °, lon °, alt m): sent as SET_GPS_GLOBAL_ORIGIN so both autopilots share it."""
    pad_lever_arm_m: tuple[float, float, float] | None = None
    """USV: the pad from the autopilot's IMU, body x forward, y left, z up (m); None: the
    config's ``world.sea.pad_lever_arm_m``."""


@dataclass
class Telemetry:
    position: np.ndarray | None = None
    """NED position and velocity [x, y, z, vx, vy, vz] of the last LOCAL_POSITION_NED."""
    position_time: float | None = None
    position_boot_ms: int = 0
    """The autopilot's time_boot_ms of that fix."""
    range_m: float | None = None
    range_time: float | None = None


@dataclass
class BridgeCounters:
    setpoints: int = 0
    offboard_requests: int = 0
    failsafes: int = 0
    events: list = field(default_factory=list)
    rejected: dict = field(default_factory=dict)
    """"message: reason" ──► how many of the autopilot's messages were refused."""

    def reject(self, what: str, detail: str) -> None:
        count_rejection(self.rejected, self.events, what, detail)


_ARDUPILOT_MODES = {Role.UAV: (ARDUCOPTER["GUIDED"], ARDUCOPTER["BRAKE"]),
                    Role.USV: (ARDUROVER["GUIDED"], ARDUROVER["HOLD"])}
"""role ──► (ArduPilot's mode for external set-points, its hold mode): ArduCopter, Rover."""


class MavlinkVehicle:
    """``uav`` or ``usv`` on an autopilot; command UAV [a_x, a_y, w_cmd], USV [a_x, a_y]."""

    def __init__(self, role: Role | str, config: Config, link: MavlinkLink,
                 options: MavlinkOptions | None = None):
        self.role, self.config, self.link = Role.parse(role), config, link
        self._guided, self._hold_mode = _ARDUPILOT_MODES[self.role]
        link.vehicle_types = VEHICLE_TYPES[self.role]
        self.options = options or MavlinkOptions()
        self.telemetry = Telemetry()
        self._counts = BridgeCounters()
        self.failed_safe: str | None = None
        self.streaming_since: float | None = None
        self.engaged = False
        self._next_request = 0.0
        self._fix_gate = ContinuityGate(3)
        self._range_gate = ContinuityGate(1)
        self.notes: list[str] = []
        """Start-up facts the agent prints (a setting this vehicle cannot follow in full)."""
        self.deck = self._own_deck()

    def _own_deck(self) -> AutopilotDeck | None:
        """The USV's deck samples when it predicts its deck (else None: x_b only)."""
        if self.role.lands or self.config.landing.deck != "predicted":
            return None
        sensor, predictor = self.config.world.sensors.deck, self.config.landing.deck_predictor
        arm = self.options.pad_lever_arm_m or self.config.world.sea.pad_lever_arm_m
        # Kept from the wait: the scenario's deck history when it sets one (the deployed USV
        # then starts as `simulate` does), else what the predictor's method needs; never more
        # than that need. The samples are fed to the predictor during the start delay and what
        # is left at step 0, with the set-points paused: 120 s of them took 0.66 s of CPU, so
        # a longer backlog would overrun step 0 toward PX4's 1 s offboard-loss timeout.
        needed = history_needed_s(predictor)
        history = min(sensor.history_s, needed) if sensor.history_s else needed
        if sensor.history_s > needed:  # said, not silently cut (the agent prints it)
            self.notes.append(f"deck history: keeps the newest {needed:.0f} s of the wait, not "
                              f"world.sensors.deck.history_s {sensor.history_s:g} s (what its "
                              "predictor needs; more would be ingested at step 0)")
        return AutopilotDeck(arm, self.options.deck_height_m, sensor.rate_hz,
                             int(np.ceil(history * sensor.rate_hz)) + 1, self._counts.reject)

    # ── start ──────────────────────────────────────────────────────────────────────────────

    def start(self) -> None:
        """Wait for the autopilot, ask for position and attitude at ≥ 1/T_s, wait for a fix."""
        self.link.wait_heartbeat(self.options.start_timeout_s)
        if self.options.origin is not None:
            lat, lon, alt = self.options.origin
            self.link.mav.set_gps_global_origin_send(self.link.master.target_system,
                                                     int(lat * 1e7), int(lon * 1e7),
                                                     int(alt * 1000))
        # Twice per step: a position at most half a step old when the agent reads it; a USV
        # that measures its deck at the deck sensor's rate, if faster.
        rate = 2.0 / self.config.sample_time
        if self.deck is not None:
            rate = max(rate, self.config.world.sensors.deck.rate_hz)
        self.link.request_interval(mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, rate)
        self.link.request_interval(mavlink.MAVLINK_MSG_ID_ATTITUDE, rate)
        deadline = self.link.clock() + self.options.start_timeout_s
        while self.telemetry.position is None:
            if self.link.clock() > deadline:
                refused = ", ".join(f"{n} {what}" for what, n in self._counts.rejected.items())
                raise MavlinkError(f"mavlink:{self.link.connection}: no plausible "
                                   f"LOCAL_POSITION_NED within {self.options.start_timeout_s:g} s"
                                   + (f" (refused: {refused})" if refused else ""))
            self._drain()
        self._take_over()

    def _take_over(self) -> None:
        """Stream neutral set-points (a* = 0, w_cmd = 0) until the autopilot is in OFFBOARD."""
        deadline = self.link.clock() + self.options.start_timeout_s
        neutral = np.zeros(self.role.nu)
        while not self._in_offboard():
            if self.link.clock() > deadline:
                raise MavlinkError(f"mavlink:{self.link.connection}: the autopilot did not "
                                   f"enter OFFBOARD/GUIDED within {self.options.start_timeout_s:g} s")
            self._drain()
            self.apply(-1, neutral)
            time.sleep(self.config.sample_time)
        self.engaged = True

    def _drain(self) -> None:
        """Take what the autopilot sent; a fix or range that is not plausible is counted and
        dropped (the state then ages into the stale-position fail-safe)."""
        for msg in self.link.poll():
            kind, now = msg.get_type(), self.link.clock()
            if kind == "LOCAL_POSITION_NED":
                fix = [msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz]
                if (why := self._fix_gate.check(fix, msg.time_boot_ms, now)) is not None:
                    self._counts.reject(f"LOCAL_POSITION_NED: {why}", format_values(fix))
                    continue
                self.telemetry.position, self.telemetry.position_time = np.array(fix), now
                self.telemetry.position_boot_ms = msg.time_boot_ms
                if self.deck is not None:
                    self.deck.position(msg.time_boot_ms, msg.z, msg.vz, now)
            elif kind == "ATTITUDE" and self.deck is not None:
                self.deck.attitude(msg, now)
            elif kind == "DISTANCE_SENSOR" and msg.orientation == DOWNWARD:
                self._range(msg, now)

    def _range(self, msg, now: float) -> None:
        """A downward range becomes the height; a first reading, or the first after the range
        went stale, must continue the height the bridge was using (altitude − deck height),
        or a rangefinder that wakes up reading 3 cm at 7 m would be a touchdown."""
        reading = plausible_range_m(msg.current_distance, msg.min_distance, msg.max_distance)
        t = self.telemetry
        if not self._range_fresh() and t.position is not None:
            self._range_gate.anchor([self._height(-float(t.position[2]))],
                                    t.position_boot_ms, t.position_time)
        why = ("invalid" if reading is None
               else self._range_gate.check([reading], msg.time_boot_ms, now))
        if why is not None:
            self._counts.reject(f"DISTANCE_SENSOR: {why}", f"{msg.current_distance} cm in "
                                f"[{msg.min_distance}, {msg.max_distance}]")
            return
        self.telemetry.range_m, self.telemetry.range_time = reading, now

    # ── Vehicle ───────────────────────────────────────────────────────────────────────────

    def read_state(self, step: int):
        """The latest state in ENU: UAVMeasurement (x_h, [h, w]) or the USV's x_b (with its
        deck samples since the last step, when it measures its deck: a USVMeasurement)."""
        self._drain()
        self._check_health()
        p, v = self._enu()
        x = np.array([p[0], p[1], v[0], v[1]])
        if not self.role.lands:
            if self.deck is None:
                return x
            # Before step 0 (the handshake's start state) the samples wait for the agent.
            deck = self.deck.take(step, self.config.sample_time, self.link.clock()) \
                if step >= 0 else ()
            return USVMeasurement(x, deck)
        # The vehicle that lands also reports its height above the pad.
        return UAVMeasurement(x, np.array([self._height(p[2]), v[2]]))

    def deck_backlog(self, run_time: float | None, limit: int) -> tuple:
        """The samples kept while waiting, once the start is agreed (their times need the
        run's clock): step 0 then takes only those that arrived after the last call."""
        if self.deck is None or run_time is None:
            return ()
        self._drain()
        return self.deck.backlog(run_time, self.link.clock(), limit)

    def start_state(self) -> np.ndarray:
        """x_h (UAV) or x_b (USV) now, in ENU, for the handshake."""
        return self.role.exchanged_state(self.read_state(-1)).copy()

    def standby(self) -> None:
        """While the agent waits for its peer and the start: stream the take-over's neutral
        set-point, or the autopilot leaves OFFBOARD on its set-point timeout before the first
        MPC command."""
        self._drain()
        self._check_health()
        self.apply(-1, np.zeros(self.role.nu))

    def _height(self, altitude: float) -> float:
        if self._range_fresh():
            return float(self.telemetry.range_m)
        return float(altitude - self.options.deck_height_m)

    def _range_fresh(self) -> bool:
        t = self.telemetry
        return t.range_time is not None and self.link.clock() - t.range_time <= self.options.stale_s

    def _check_health(self) -> None:
        if self.failed_safe:
            return
        if self.engaged and not self._in_offboard():
            self._released()
            return
        age = self.link.clock() - (self.telemetry.position_time or -np.inf)
        if self.link.heartbeat_age() > self.options.heartbeat_timeout_s:
            self.hold(f"autopilot heartbeat lost for {self.link.heartbeat_age():.1f} s")
        elif age > self.options.stale_s:
            self.hold(f"position data stale for {age:.2f} s")

    def apply(self, step: int, command: np.ndarray) -> None:
        if self.failed_safe:
            return
        now = self.link.clock()
        self.link.send_setpoint(self._setpoint(command), int(now * 1000))
        self._counts.setpoints += 1
        self.streaming_since = self.streaming_since if self.streaming_since is not None else now
        self._engage(now)

    def _setpoint(self, command: np.ndarray):
        """The role's set-point (``role.spec.setpoint_mask``): accelerations for the UAV, the
        next planned velocity for the USV."""
        return {Role.UAV: self._acceleration_setpoint,
                Role.USV: self._velocity_setpoint}[self.role](command)

    def _acceleration_setpoint(self, command: np.ndarray):
        v = self.config.uav.vertical
        climb = -self.telemetry.position[5]
        return uav_setpoint(command, climb, v.tau_w, v.k_w)

    @cached_property
    def _usv_model(self):
        return usv_model(self.config)

    def _velocity_setpoint(self, command: np.ndarray):
        p, v = self._enu()
        x_b = np.array([p[0], p[1], v[0], v[1]])
        return usv_setpoint(self._usv_model.step(x_b, np.asarray(command, float))[2:4])

    def _enu(self) -> tuple[np.ndarray, np.ndarray]:
        """Position and velocity of the last LOCAL_POSITION_NED, in ENU."""
        ned = self.telemetry.position
        return swap_enu_ned(ned[:3]), swap_enu_ned(ned[3:])

    def _engage(self, now: float) -> None:
        """Request OFFBOARD / GUIDED once set-points have streamed long enough, until granted:
        the take-over only — once granted, leaving it is the pilot's or the autopilot's call."""
        if self.engaged or self._in_offboard() or \
                now - self.streaming_since < self.options.engage_after_s:
            return
        if now >= self._next_request:
            self.link.set_mode(("OFFBOARD", None), self._guided)
            self._counts.offboard_requests += 1
            self._next_request = now + 1.0

    def _in_offboard(self) -> bool:
        mode = self.link.state.custom_mode
        if self.link.is_px4:
            return (mode & 0x00FF0000) == px4_custom_mode("OFFBOARD")
        return mode == self._guided

    def hold(self, reason: str) -> None:
        """Stop the MPC set-points for good and command the autopilot's hold; log it."""
        if self.failed_safe:
            return
        self.failed_safe = reason
        self._counts.failsafes += 1
        self._counts.events.append(f"failsafe: {reason}")
        self._command_hold()

    def _released(self) -> None:
        """The autopilot left OFFBOARD / GUIDED after the take-over (the pilot's mode switch,
        or its own fail-safe): stop the set-points for good and command nothing — asking for
        OFFBOARD again, or for the hold, would take the vehicle back from the pilot."""
        mode = self.link.state.custom_mode
        name = px4_mode_name(mode) if self.link.is_px4 else f"mode {mode}"
        self.failed_safe = f"autopilot left offboard control (now {name}); no command sent"
        self._counts.failsafes += 1
        self._counts.events.append(f"failsafe: {self.failed_safe}")

    def _command_hold(self) -> None:
        self.link.set_mode(("AUTO", "LOITER"), self._hold_mode)

    def counters(self) -> dict:
        c = self._counts
        link = self.link.state
        deck = {} if self.deck is None else {"deck_samples": self.deck.delivered}
        return {**deck, "setpoints": c.setpoints, "offboard_requests": c.offboard_requests,
                "failsafes": c.failsafes, "rejected": {**link.rejected, **c.rejected},
                "autopilot": None if link.locked is None else list(link.locked),
                "events": [*link.first_rejections, *c.events]}

    def close(self, reason: StopReason) -> None:
        """The agent is done (``reason``: why the runner stopped, e.g. ``landed``): the UAV
        gets LAND only after a real touchdown, else the autopilot's hold, like the USV; no
        more set-points."""
        if not self.failed_safe:
            if self.role.lands and reason == StopReason.LANDED and self.touched_down():
                self.link.command(mavlink.MAV_CMD_NAV_LAND)
                self._counts.events.append("LAND commanded (touchdown)")
            else:
                self._command_hold()
                self._counts.events.append(f"hold commanded at stop ({reason})")
        self.failed_safe = self.failed_safe or "closed"
        self.link.poll()
        self.link.close()

    def touched_down(self) -> bool:
        """The vehicle's own last accepted fix, fresh, has the UAV on the pad (every fix before
        it passed the continuity gate, so the descent to it was plausible)."""
        t = self.telemetry
        if t.position_time is None or self.link.clock() - t.position_time > self.options.stale_s:
            return False
        return self._height(-float(t.position[2])) <= self.config.landing_tolerance_m
