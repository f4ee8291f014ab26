"""One MAVLink connection to an autopilot: heartbeats, message intervals, modes, commands.

No threads: the owner calls :meth:`MavlinkLink.poll` once per control step, which drains what
arrived and sends this side's 1 Hz HEARTBEAT when it is due.
"""

from __future__ import annotations

import hashlib
import socket
import time
from dataclasses import dataclass, field
from collections.abc import Callable
from pathlib import Path

from pymavlink import mavutil

from ..errors import DmpcError
from .plausibility import count_rejection

mavlink = mavutil.mavlink

ONBOARD_COMPUTER = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER
HEARTBEAT_PERIOD_S = 1.0
MAX_MESSAGES_PER_POLL = 500
"""An autopilot streams tens of messages per control step; a flood on the link (anyone can
send to a UDP port) must not keep one poll, and so the control loop, from returning."""


class MavlinkError(DmpcError):
    """The autopilot could not be reached, or refused what the agent needs."""


MIN_PASSPHRASE_BYTES = 16
NETWORK_SCHEMES = {"udp": False, "udpin": False, "udpout": True, "udpbcast": True,
                   "tcp": True, "tcpin": False}
"""pymavlink's network connections ──► whether HOST is a destination to resolve."""


def check_connection(connection: str, option: str) -> None:
    """``option`` (``--mavlink `` or ``--vehicle mavlink:``) ``connection``: a network
    connection string's port is 1…65535 and a destination host resolves
    (pymavlink would fail on the first send, or drop every packet silently); serial devices
    are checked by opening them."""
    scheme, _, address = connection.partition(":")
    if scheme not in NETWORK_SCHEMES:
        return
    host, colon, port = address.rpartition(":")
    if not colon or not host or not port.isdigit() or not 0 < int(port) <= 65535:
        raise MavlinkError(f"{option}{connection}: expected {scheme}:HOST:PORT with a port "
                           "in 1..65535")
    if NETWORK_SCHEMES[scheme]:
        try:
            socket.getaddrinfo(host, int(port))
        except (OSError, UnicodeError) as exc:
            raise MavlinkError(f"{option}{connection}: cannot resolve host {host!r} "
                               f"({exc})") from None


def read_signing_key(path: str | None, option: str) -> bytes | None:
    """The MAVLink 2 signing key of a passphrase file: SHA-256 of its bytes (surrounding
    whitespace stripped), as MAVProxy's ``signing setup PASSPHRASE`` derives it, so the
    autopilot can be given the same key with MAVProxy. None without a file."""
    if path is None:
        return None
    file = Path(path)
    if not file.is_file():  # a FIFO or a device would block the start
        raise MavlinkError(f"{option}: {path} is not a readable regular file")
    try:
        passphrase = file.read_bytes().strip()
    except OSError as exc:
        raise MavlinkError(f"{option}: cannot read {path}: {exc.strerror or exc}") from None
    if len(passphrase) < MIN_PASSPHRASE_BYTES:
        raise MavlinkError(f"{option}: {path} holds {len(passphrase)} bytes; a signing "
                           f"passphrase needs at least {MIN_PASSPHRASE_BYTES} (e.g. "
                           f"`openssl rand -hex 32 > {path}`)")
    # MAVProxy takes one word (``args[0]``) and encodes it as ASCII: anything else would give
    # the autopilot another key, and the link would hear nothing but "unsigned" messages.
    if not all(0x21 <= byte <= 0x7E for byte in passphrase):
        raise MavlinkError(f"{option}: {path} is not one word of printable ASCII (what "
                           f"MAVProxy's `signing setup PASSPHRASE` can be given; e.g. "
                           f"`openssl rand -hex 32 > {path}`)")
    return hashlib.sha256(passphrase).digest()


def open_connection(connection: str, key: bytes | None = None, **kwargs):
    """``mavutil.mavlink_connection(connection, **kwargs)``; with a 32-byte ``key`` it speaks
    MAVLink 2, signs what it sends and refuses every message without a valid signature
    (pymavlink hands those back as BAD_DATA "Invalid signature")."""
    master = mavutil.mavlink_connection(connection, **kwargs)
    if key is not None:
        # MAVLink 2 on this connection only (the MAVLINK20 variable would switch the process).
        from pymavlink.dialects.v20 import all as mavlink2
        master.mav = mavlink2.MAVLink(master, srcSystem=master.source_system,
                                      srcComponent=master.source_component)
        master.mav.robust_parsing = master.robust_parsing
        master.WIRE_PROTOCOL_VERSION = "2.0"
        master.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=None)
        master.mav.check_signature = _verify_before_advancing(master.mav)
    return master


def _verify_before_advancing(mav):
    """pymavlink's ``check_signature`` with the replay window advanced only by a valid
    signature: pymavlink (2.4.50) stores a message's timestamp for its (link id, system,
    component) before checking the signature, so one forged packet with a future timestamp in
    the autopilot's name made every genuine message after it "old" (a one-packet denial of
    service); the replay rule (a stream's timestamps only increase) is unchanged."""
    check, streams = mav.check_signature, mav.signing.stream_timestamps

    def verified(msgbuf, src_system, src_component):
        key = (msgbuf[-13], src_system, src_component)
        before = streams.get(key)
        if check(msgbuf, src_system, src_component):
            return True
        if before is None:
            streams.pop(key, None)
        else:
            streams[key] = before
        return False

    return verified


FAMILIES = (mavlink.MAV_AUTOPILOT_PX4, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA)
"""The autopilots the bridge speaks (their mode numbers below); others are never locked."""
_TYPES = {"uav": ("QUADROTOR", "COAXIAL", "HELICOPTER", "HEXAROTOR", "OCTOROTOR", "TRICOPTER",
                  "DODECAROTOR", "DECAROTOR", "GENERIC_MULTIROTOR", "VTOL_DUOROTOR",
                  "VTOL_QUADROTOR", "VTOL_TILTROTOR"),
          "usv": ("SURFACE_BOAT", "GROUND_ROVER")}
VEHICLE_TYPES = {role: frozenset(getattr(mavlink, f"MAV_TYPE_{name}") for name in names)
                 for role, names in _TYPES.items()}
"""Agent role ──► HEARTBEAT.type of an autopilot it may take as its vehicle (a UAV agent
must not lock onto the boat's autopilot on a shared network, nor onto a camera)."""


# Hold / land / offboard per autopilot, as DO_SET_MODE (base mode flag, custom mode numbers).
PX4_MAIN = {"POSCTL": 3, "AUTO": 4, "OFFBOARD": 6}
PX4_SUB = {"LOITER": 3, "LAND": 6}
ARDUCOPTER = {"GUIDED": 4, "LOITER": 5, "LAND": 9, "BRAKE": 17}
ARDUROVER = {"HOLD": 4, "GUIDED": 15}


def px4_custom_mode(main: str, sub: str | None = None) -> int:
    """PX4's custom_mode: main mode in bits 16–23, sub mode in bits 24–31."""
    return (PX4_MAIN[main] << 16) | ((PX4_SUB[sub] if sub else 0) << 24)


def px4_mode_name(custom_mode: int) -> str:
    main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
    names = {v: k for k, v in PX4_MAIN.items()}
    subs = {v: k for k, v in PX4_SUB.items()}
    name = names.get(main, f"MAIN{main}")
    return f"{name}.{subs.get(sub, sub)}" if main == PX4_MAIN["AUTO"] else name


@dataclass
class LinkState:
    """What the autopilot last said about itself."""

    autopilot: int | None = None
    """HEARTBEAT.autopilot: MAV_AUTOPILOT_PX4 (12) or MAV_AUTOPILOT_ARDUPILOTMEGA (3)."""
    locked: tuple[int, int] | None = None
    """(system id, component id) of the autopilot, fixed by its first HEARTBEAT."""
    custom_mode: int = 0
    last_heartbeat: float | None = None
    acks: dict[int, int] = field(default_factory=dict)
    """command id ──► last COMMAND_ACK result."""
    rejected: dict[str, int] = field(default_factory=dict)
    """reason ──► messages dropped: ``stranger`` (not the locked autopilot), ``unsigned``
    (no valid signature with signing on), ``bad_data``, ``autopilot_changed`` (a heartbeat
    of the locked id claiming another autopilot family)."""
    first_rejections: list[str] = field(default_factory=list)
    """A line on the first message dropped for each reason."""

    def reject(self, reason: str, detail: str) -> None:
        count_rejection(self.rejected, self.first_rejections, reason, detail)


class MavlinkLink:
    """A pymavlink connection (``udpin:0.0.0.0:14540``, ``/dev/ttyUSB0`` with ``baud``...).

    It locks onto the autopilot: the first HEARTBEAT of an autopilot (not a GCS, not a
    companion computer; of system ``autopilot_sysid`` when given) fixes its system and
    component id, its family (PX4 / ArduPilot) and the set-points' target for the rest of the
    connection. Every message from another sender is dropped and counted
    (``state.rejected``): a stranger's heartbeat neither re-targets the link nor keeps its
    heartbeat fail-safe alive, a stranger's position never becomes the vehicle's. With a
    ``signing_key`` (32 bytes) the link speaks MAVLink 2, signs what it sends and drops
    every message without a valid signature.
    """

    def __init__(self, connection: str, baud: int = 921600, source_system: int = 245,
                 clock: Callable[[], float] = time.monotonic, autopilot_sysid: int | None = None,
                 signing_key: bytes | None = None):
        check_connection(connection, "--vehicle mavlink:")
        try:
            self.master = open_connection(connection, signing_key, baud=baud,
                                          source_system=source_system,
                                          source_component=ONBOARD_COMPUTER)
        except (OSError, ValueError) as exc:
            raise MavlinkError(f"--vehicle mavlink:{connection}: cannot open ({exc})") from None
        self.connection, self.clock = connection, clock
        self.autopilot_sysid = autopilot_sysid
        self.vehicle_types: frozenset[int] | None = None
        """HEARTBEAT.type values it may lock onto (None: any vehicle but a GCS)."""
        self.state = LinkState()
        self._next_heartbeat = 0.0

    @property
    def mav(self):
        return self.master.mav

    def wait_heartbeat(self, timeout_s: float) -> None:
        """Block until the autopilot's HEARTBEAT arrives (answering with ours meanwhile)."""
        deadline = self.clock() + timeout_s
        while self.state.last_heartbeat is None:
            if self.clock() > deadline:
                raise MavlinkError(f"mavlink:{self.connection}: no autopilot HEARTBEAT within "
                                   f"{timeout_s:g} s")
            self.poll()
            time.sleep(0.01)

    def poll(self) -> list:
        """Every message that arrived since the last call; sends our heartbeat when due."""
        now = self.clock()
        if now >= self._next_heartbeat:
            self.mav.heartbeat_send(mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                                    mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE)
            self._next_heartbeat = now + HEARTBEAT_PERIOD_S
        messages = []
        for _ in range(MAX_MESSAGES_PER_POLL):
            if (msg := self.master.recv_match(blocking=False)) is None:
                return messages
            if self._note(msg, now):
                messages.append(msg)
        self.state.reject("flood", f"more than {MAX_MESSAGES_PER_POLL} messages in one poll "
                                   "(the rest wait for the next)")
        return messages

    def _note(self, msg, now: float) -> bool:
        """Whether ``msg`` is the locked autopilot's (taking its heartbeat and acks)."""
        kind, origin = msg.get_type(), (msg.get_srcSystem(), msg.get_srcComponent())
        if kind == "BAD_DATA":
            signature = "signature" in str(getattr(msg, "reason", ""))
            self.state.reject("unsigned" if signature else "bad_data", str(msg.reason))
            return False
        if self.state.locked is None and kind == "HEARTBEAT" and self._is_autopilot(msg):
            self._lock(msg)
        if origin != self.state.locked:
            self.state.reject("stranger", f"{kind} from system {origin[0]} component {origin[1]}")
            return False
        if kind == "HEARTBEAT":
            if msg.autopilot != self.state.autopilot:
                self.state.reject("autopilot_changed", f"HEARTBEAT.autopilot {msg.autopilot}")
                return False
            self.state.custom_mode, self.state.last_heartbeat = msg.custom_mode, now
        elif kind == "COMMAND_ACK":
            self.state.acks[msg.command] = msg.result
        return True

    def _is_autopilot(self, msg) -> bool:
        vehicle = (msg.type != mavlink.MAV_TYPE_GCS if self.vehicle_types is None
                   else msg.type in self.vehicle_types)
        return (msg.get_srcComponent() != ONBOARD_COMPUTER and vehicle
                and msg.autopilot in FAMILIES
                and self.autopilot_sysid in (None, msg.get_srcSystem()))

    def _lock(self, msg) -> None:
        self.state.locked = (msg.get_srcSystem(), msg.get_srcComponent())
        self.state.autopilot = msg.autopilot
        self.master.target_system, self.master.target_component = self.state.locked

    def heartbeat_age(self) -> float:
        last = self.state.last_heartbeat
        return float("inf") if last is None else self.clock() - last

    def command(self, command: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.mav.command_long_send(self.master.target_system, self.master.target_component,
                                   command, 0, *p)

    def request_interval(self, message_id: int, rate_hz: float) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL: ``message_id`` streamed at ``rate_hz``."""
        self.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, message_id, 1e6 / rate_hz)

    @property
    def is_px4(self) -> bool:
        return self.state.autopilot == mavlink.MAV_AUTOPILOT_PX4

    def set_mode(self, px4: tuple[str, str | None], ardupilot: int) -> None:
        """DO_SET_MODE with PX4's (main, sub) mode or ArduPilot's mode number."""
        flag = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.is_px4:
            main, sub = px4
            self.command(mavlink.MAV_CMD_DO_SET_MODE, flag, PX4_MAIN[main],
                         PX4_SUB[sub] if sub else 0)
        else:
            self.command(mavlink.MAV_CMD_DO_SET_MODE, flag, ardupilot)

    def send_setpoint(self, setpoint, time_boot_ms: int) -> None:
        vx, vy, vz = setpoint.velocity
        ax, ay, az = setpoint.acceleration
        self.mav.set_position_target_local_ned_send(
            time_boot_ms & 0xFFFFFFFF, self.master.target_system, self.master.target_component,
            mavlink.MAV_FRAME_LOCAL_NED, setpoint.type_mask, 0, 0, 0, vx, vy, vz, ax, ay, az,
            0, 0)

    def close(self) -> None:
        self.master.close()
