"""A PX4-like test autopilot on a UDP link that turns hostile 3 s after OFFBOARD.

It speaks what the bridge needs: HEARTBEAT at 1 Hz (PX4 custom modes), LOCAL_POSITION_NED at
40 Hz whatever interval is asked, COMMAND_ACK, DO_SET_MODE (OFFBOARD granted once a few
set-points have arrived), NAV_LAND. It hovers at ``height_m`` (or descends at
``descent_mps`` after OFFBOARD, to the pad at 0) and, ``hostile_after_s`` after OFFBOARD,
misbehaves in one chosen way (``HOSTILITIES``). Unlike ``vehicle-sim`` it has no plant: the
fixes are scripted, so a test knows exactly what the bridge was told.
"""

from __future__ import annotations

import threading
import time

from pymavlink import mavutil

from dmpc_codegen.mavlink.link import PX4_MAIN, open_connection, px4_custom_mode

mavlink = mavutil.mavlink
RATE_HZ = 40.0
STRANGER_SYSID = 42

HOSTILITIES = {
    "nan_fix": "every position entry NaN",
    "nan_vz": "only vz NaN",
    "huge_fix": "every entry 1e30 (height -1e30)",
    "jump_to_pad": "the height jumps from height_m to 1 cm in one fix",
    "stranger_heartbeat": "its own heartbeats stop; system 42 (ArduPilot) heartbeats at 10 Hz",
    "stranger_position": "system 42 streams LOCAL_POSITION_NED 20 m up at 40 Hz",
    "unsigned": "unsigned LOCAL_POSITION_NED 20 m up from its own system id (signing on)",
    "range_to_pad": "the downward DISTANCE_SENSOR jumps from height_m to 3 cm in one reading",
    "range_invalid": "the DISTANCE_SENSOR reads 3 cm with min_distance 5 cm (MAVLink: invalid)",
    "range_appears_at_pad": "a downward DISTANCE_SENSOR, silent till then, first reads 3 cm",
    "range_appears": "a downward DISTANCE_SENSOR, silent till then, reads the true height",
}
RANGE_CM = (2, 4000)
"""The rangefinder's [min_distance, max_distance] (with ``rangefinder=True``)."""


class HostileAutopilot:
    """Runs in a thread between ``__enter__`` and ``__exit__``; ``commands`` holds every
    COMMAND_LONG it received as (command, target_system, param1, param2, param3)."""

    def __init__(self, port: int, hostility: str | None = None, *, height_m: float = 7.0,
                 descent_mps: float = 0.0, hostile_after_s: float | None = 3.0,
                 key: bytes | None = None, sysid: int = 1, rangefinder: bool = False):
        assert hostility is None or hostility in HOSTILITIES, hostility
        self.hostility, self.height_m, self.descent_mps = hostility, height_m, descent_mps
        self.hostile_after_s, self.rangefinder = hostile_after_s, rangefinder
        url = f"udpout:127.0.0.1:{port}"
        self.conn = open_connection(url, key, source_system=sysid, source_component=1)
        self.stranger = open_connection(url, key, source_system=STRANGER_SYSID,
                                        source_component=1)
        # Same system id as the autopilot, but no signing key: what a spoofer can send.
        self.unsigned = open_connection(url, None, source_system=sysid, source_component=1)
        self.mode = px4_custom_mode("POSCTL")
        self.setpoints = 0
        self.commands: list[tuple] = []
        self.offboard_at: float | None = None
        self.boot = time.monotonic()
        self.done = threading.Event()
        self.turn_hostile = threading.Event()
        """With ``hostile_after_s=None`` it turns hostile when the test sets this."""
        self.thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> HostileAutopilot:
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.done.set()
        self.thread.join(5)
        for conn in (self.conn, self.stranger, self.unsigned):
            conn.close()

    # ── what it does ────────────────────────────────────────────────────────────────────

    def hostile(self, now: float) -> bool:
        if self.hostile_after_s is None:
            return self.turn_hostile.is_set()
        return self.offboard_at is not None and now - self.offboard_at >= self.hostile_after_s

    def height(self, now: float) -> float:
        if self.offboard_at is None:
            return self.height_m
        return max(0.0, self.height_m - self.descent_mps * (now - self.offboard_at))

    def _run(self) -> None:
        k, next_heartbeat = 0, self.boot
        while not self.done.is_set():
            now = time.monotonic()
            while (msg := self.conn.recv_match(blocking=False)) is not None:
                self._handle(msg, now)
            if now >= next_heartbeat:
                self._heartbeats(now)
                next_heartbeat = now + (0.1 if self.hostility == "stranger_heartbeat" else 1.0)
            self._fixes(now)
            k += 1
            time.sleep(max(0.0, self.boot + k / RATE_HZ - time.monotonic()))

    def _heartbeats(self, now: float) -> None:
        flags = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        if self.hostility == "stranger_heartbeat" and self.hostile(now):
            self.stranger.mav.heartbeat_send(mavlink.MAV_TYPE_QUADROTOR,
                                             mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, flags, 4,
                                             mavlink.MAV_STATE_ACTIVE)
            return
        if now - getattr(self, "_last_own_heartbeat", -1.0) >= 1.0:
            self._last_own_heartbeat = now
            self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4,
                                         flags, self.mode, mavlink.MAV_STATE_ACTIVE)

    def _fixes(self, now: float) -> None:
        t_ms = int((now - self.boot) * 1000)
        h = self.height(now)
        descending = self.offboard_at is not None and h > 0.0
        fix = [0.0, 0.0, -h, 0.0, 0.0, self.descent_mps if descending else 0.0]
        if self.hostile(now):
            fix = self._hostile_fix(fix, t_ms)
        if fix is not None:
            self.conn.mav.local_position_ned_send(t_ms, *fix)
        appears = self.hostility in ("range_appears", "range_appears_at_pad")
        if self.rangefinder or (appears and self.hostile(now)):
            self._range(now, t_ms, h)

    def _range(self, now: float, t_ms: int, h: float) -> None:
        low, high, reading = *RANGE_CM, int(h * 100)
        if self.hostile(now) and self.hostility in ("range_to_pad", "range_invalid",
                                                    "range_appears_at_pad"):
            reading, low = 3, (5 if self.hostility == "range_invalid" else low)
        self.conn.mav.distance_sensor_send(t_ms, low, high, reading, 0, 0,
                                           mavlink.MAV_SENSOR_ROTATION_PITCH_270, 0)

    def _hostile_fix(self, fix: list, t_ms: int) -> list | None:
        nan, up20 = float("nan"), [0.0, 0.0, -20.0, 0.0, 0.0, 0.0]
        if self.hostility == "nan_fix":
            return [nan, nan, nan, *fix[3:]]
        if self.hostility == "nan_vz":
            return [*fix[:5], nan]
        if self.hostility == "huge_fix":
            return [1e30] * 6
        if self.hostility == "jump_to_pad":
            return [0.0, 0.0, -0.01, 0.0, 0.0, 0.0]
        if self.hostility == "stranger_position":
            self.stranger.mav.local_position_ned_send(t_ms, *up20)
        if self.hostility == "unsigned":
            self.unsigned.mav.local_position_ned_send(t_ms, *up20)
        return fix

    # ── what it hears ────────────────────────────────────────────────────────────────────

    def _handle(self, msg, now: float) -> None:
        kind = msg.get_type()
        if kind == "SET_POSITION_TARGET_LOCAL_NED":
            self.setpoints += 1
        elif kind == "COMMAND_LONG":
            self.commands.append((msg.command, msg.target_system, msg.param1, msg.param2,
                                  msg.param3))
            self.conn.mav.command_ack_send(msg.command, self._command(msg, now))

    def _command(self, msg, now: float) -> int:
        if msg.command == mavlink.MAV_CMD_DO_SET_MODE:
            main, sub = int(msg.param2), int(msg.param3)
            if main == PX4_MAIN["OFFBOARD"]:
                if self.setpoints < 3:
                    return mavlink.MAV_RESULT_TEMPORARILY_REJECTED
                self.offboard_at = self.offboard_at or now
            self.mode = (main << 16) | (sub << 24 if main == PX4_MAIN["AUTO"] else 0)
        elif msg.command == mavlink.MAV_CMD_NAV_LAND:
            self.mode = px4_custom_mode("AUTO", "LAND")
        return mavlink.MAV_RESULT_ACCEPTED

    def received(self, command: int) -> list[tuple]:
        return [c for c in self.commands if c[0] == command]
