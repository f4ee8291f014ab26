"""The MAVLink bridge against an autopilot that lies, and against strangers on its link.

The autopilot is ``tests/helpers/hostile_autopilot.py`` on UDP loopback; the bridge is the agents'
:class:`MavlinkVehicle`, flown step by step as the deployed runner does (read_state, apply).
Every wait is a condition with a deadline, so a loaded machine only makes the tests slower.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20.all import MAVError as MAVError2

from dmpc_codegen.config import load_config
from dmpc_codegen.mavlink.link import (MAX_MESSAGES_PER_POLL, MavlinkError, MavlinkLink, mavlink,
                                      open_connection, px4_custom_mode, read_signing_key)
from dmpc_codegen.mavlink.plausibility import (PLAUSIBLE_RATE_MPS, JUMP_SLACK_M, ContinuityGate, Reject,
                                               plausible_range_m)
from dmpc_codegen.mavlink.vehicle import MavlinkOptions, MavlinkVehicle

from .helpers.autopilot import Autopilot
from .helpers.hostile_autopilot import HostileAutopilot
from .helpers.net import wait_for
from .helpers.scenarios import write_small_scenario

CONFIG = load_config("configs/scenarios/nominal.yaml")
PX4_HOLD = (mavlink.MAV_CMD_DO_SET_MODE, 4.0, 3.0)  # AUTO.LOITER: (command, main, sub)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def fly(vehicle: MavlinkVehicle, until, timeout_s: float = 20.0) -> list:
    """Steps of the deployed runner (read, apply a gentle descent) until ``until(vehicle)``
    or the deadline; returns every state read."""
    states, deadline, k = [], time.monotonic() + timeout_s, 0
    while not until(vehicle):
        assert time.monotonic() < deadline, f"not reached in {timeout_s} s: {vehicle.counters()}"
        states.append(vehicle.read_state(k))
        vehicle.apply(k, np.array([0.0, 0.0, -0.2]))
        k += 1
        time.sleep(CONFIG.sample_time)
    return states


def holds_sent(autopilot: HostileAutopilot) -> list:
    return [c for c in autopilot.commands if (c[0], c[3], c[4]) == PX4_HOLD]


def started(port: int, **options) -> MavlinkVehicle:
    vehicle = MavlinkVehicle("uav", CONFIG, MavlinkLink(f"udpin:127.0.0.1:{port}"),
                             MavlinkOptions(**options))
    vehicle.start()
    return vehicle


# ── the plausibility gate, on exact cases ────────────────────────────────────────────────

def test_a_position_may_move_at_most_the_speed_bound_times_the_time_between_fixes():
    gate = ContinuityGate(1)
    assert gate.check([7.0], boot_ms=1000, now=10.0) is None
    # 25 ms later: 20 m/s × 0.025 s + slack = 0.5 m + 1 m.
    limit = PLAUSIBLE_RATE_MPS * 0.025 + JUMP_SLACK_M
    assert gate.check([7.0 - limit - 1e-6], boot_ms=1025, now=10.025) == Reject.JUMP
    # A stream of refused fixes never re-anchors: each is judged over one fix period from
    # the last accepted position, however long ago that was.
    for k in range(2, 40):
        assert gate.check([0.01], boot_ms=1000 + 25 * k, now=10 + 0.025 * k) == Reject.JUMP
    assert gate.check([7.0 - limit + 1e-6], boot_ms=2025, now=11.025) is None


def test_a_lying_autopilot_clock_cannot_stretch_the_allowed_jump():
    gate = ContinuityGate(1, max_gap_s=0.5)
    assert gate.check([7.0], boot_ms=2**32 - 10, now=10.0) is None
    # time_boot_ms wrapped: 20 ms, not −4.3e9 ms.
    assert gate.check([7.5], boot_ms=10, now=10.02) is None
    # It claims 1000 s passed in 0.02 s of receipt: at most 0.02 + 0.5 s count (51 m + slack).
    assert gate.check([7.5 + 60.0], boot_ms=1_000_010, now=10.04) == Reject.JUMP


def test_a_fix_that_jumps_to_the_pad_while_its_clock_skips_half_a_second_is_refused():
    """7 m to 1 cm in one fix, time_boot_ms 0.5 s on after 25 ms of receipt: the allowance
    (100 m/s × up to 0.525 s) let it through, and the agent reported 'landed' at 7 m."""
    gate = ContinuityGate(1)
    assert gate.check([7.0], boot_ms=1000, now=10.0) is None
    assert gate.check([0.01], boot_ms=1500, now=10.025) == Reject.JUMP
    # An honest descent at a believable speed is accepted fix by fix.
    for k in range(1, 40):
        assert gate.check([7.0 - 0.05 * k], boot_ms=1500 + 25 * k, now=10.025 + 0.025 * k) is None


def test_an_autopilot_clock_that_steps_back_grants_no_time_for_a_jump():
    """time_boot_ms 1 ms earlier than the previous fix's (a reordered or lying message) wrapped
    to 49 days, capped at the receipt gap + max_gap_s: a 40 m jump was allowed."""
    gate = ContinuityGate(1, max_gap_s=0.5)
    assert gate.check([7.0], boot_ms=1000, now=10.0) is None
    assert gate.check([7.0 - 40.0], boot_ms=999, now=10.02) == Reject.JUMP
    # No time passed on its clock: only the slack is allowed.
    assert gate.check([7.0 - JUMP_SLACK_M - 1e-6], boot_ms=999, now=10.04) == Reject.JUMP
    assert gate.check([7.0 - JUMP_SLACK_M + 1e-6], boot_ms=999, now=10.06) is None


@pytest.mark.parametrize("values, reason", [
    ([math.nan, 0.0, -7.0, 0.0, 0.0, 0.0], Reject.NON_FINITE),
    ([0.0, 0.0, -7.0, 0.0, 0.0, math.inf], Reject.NON_FINITE),
    ([0.0, 0.0, -1e4 - 1.0, 0.0, 0.0, 0.0], Reject.OUT_OF_RANGE),
    ([0.0, 0.0, -7.0, 0.0, 0.0, 100.5], Reject.OUT_OF_RANGE),
    ([0.0, 0.0, -1e4, 0.0, 0.0, -100.0], None),
])
def test_a_first_fix_must_be_finite_with_positions_and_speeds_within_the_config_bounds(
        values, reason):
    assert ContinuityGate(3).check(values, boot_ms=0, now=0.0) == reason


# ── the bridge against a lying autopilot ─────────────────────────────────────────────────

@pytest.mark.realtime
@pytest.mark.parametrize("hostility", ["nan_fix", "nan_vz", "huge_fix", "jump_to_pad"])
def test_an_implausible_fix_is_refused_counted_and_ends_in_the_stale_position_hold(hostility):
    port = free_port()
    with HostileAutopilot(port, hostility, height_m=7.0, hostile_after_s=1.0) as autopilot:
        vehicle = started(port)
        states = fly(vehicle, lambda v: v.failed_safe, timeout_s=30)
        assert vehicle.failed_safe.startswith("position data stale"), vehicle.failed_safe
        heights = [s.x_v[0] for s in states]
        # What the agent read stayed the last plausible state: finite, never a touchdown.
        assert all(np.all(np.isfinite(np.r_[s.x_h, s.x_v])) for s in states)
        assert min(heights) > 6.0, min(heights)
        rejected = vehicle.counters()["rejected"]
        reason = {"nan_fix": "non_finite", "nan_vz": "non_finite", "huge_fix": "out_of_range",
                  "jump_to_pad": "jump"}[hostility]
        assert rejected.get(f"LOCAL_POSITION_NED: {reason}", 0) > 0, rejected
        assert any(e.startswith(f"rejected LOCAL_POSITION_NED: {reason}")
                   for e in vehicle.counters()["events"])
        # The hold reached the autopilot (PX4 AUTO.LOITER, DO_SET_MODE 4/3).
        assert fly(vehicle, lambda v: holds_sent(autopilot), timeout_s=10) is not None
        vehicle.link.close()


@pytest.mark.realtime
def test_a_start_with_only_implausible_fixes_says_they_were_refused():
    """Was: "no LOCAL_POSITION_NED within 2 s" while 80 fixes had arrived, all NaN."""
    port = free_port()
    with HostileAutopilot(port, "nan_fix", hostile_after_s=None) as autopilot:
        autopilot.turn_hostile.set()
        with pytest.raises(MavlinkError, match=r"no plausible LOCAL_POSITION_NED within 2 s "
                                               r"\(refused: \d+ LOCAL_POSITION_NED: non_finite\)"):
            started(port, start_timeout_s=2.0)


@pytest.mark.realtime
def test_a_plausible_descent_to_the_pad_is_accepted_fix_by_fix():
    port = free_port()
    with HostileAutopilot(port, None, height_m=4.0, descent_mps=1.0):
        vehicle = started(port)
        states = fly(vehicle, lambda v: v.telemetry.position[2] >= -CONFIG.landing_tolerance_m)
        # (Only the gate's counts: on a shared machine another test's autopilot may send to
        # this port; the link drops it as a stranger, which is not this test's concern.)
        gate = [k for k in vehicle.counters()["rejected"] if k.startswith("LOCAL_POSITION")]
        assert not vehicle.failed_safe and gate == [], vehicle.counters()
        heights = [s.x_v[0] for s in states]
        assert max(heights) > 1.0 and np.all(np.diff(heights) <= 0)
        vehicle.link.close()


@pytest.mark.realtime
@pytest.mark.parametrize("hostility, reason", [("range_to_pad", "jump"),
                                               ("range_invalid", "invalid")])
def test_a_rangefinder_reading_the_pad_in_one_jump_or_outside_its_range_is_not_a_height(
        hostility, reason):
    port = free_port()
    with HostileAutopilot(port, hostility, rangefinder=True, hostile_after_s=0.0):
        vehicle = started(port)
        assert vehicle.telemetry.range_m == pytest.approx(7.0)  # the rangefinder was taken
        states = fly(vehicle, lambda v: v.counters()["rejected"].get(
            f"DISTANCE_SENSOR: {reason}", 0) > 80)
        assert min(s.x_v[0] for s in states) > 6.0  # the range said 3 cm
        assert not vehicle.failed_safe and not vehicle.touched_down()
        vehicle.link.close()


@pytest.mark.realtime
def test_a_rangefinder_that_wakes_up_reading_the_pad_at_7_m_is_not_a_touchdown():
    """Its first reading was taken whatever the height so far: 3 cm at 7 m read as landed and
    the stop commanded LAND in the air."""
    port = free_port()
    with HostileAutopilot(port, "range_appears_at_pad", hostile_after_s=0.0) as autopilot:
        vehicle = started(port)
        states = fly(vehicle, lambda v: v.counters()["setpoints"] > 60)
        assert min(s.x_v[0] for s in states) > 6.9 and not vehicle.touched_down()
        assert vehicle.counters()["rejected"]["DISTANCE_SENSOR: jump"] > 20
        vehicle.close("landed")
        assert wait_for(lambda: holds_sent(autopilot))
        assert not autopilot.received(mavlink.MAV_CMD_NAV_LAND)


@pytest.mark.realtime
def test_a_rangefinder_that_wakes_up_agreeing_with_the_altitude_becomes_the_height():
    port = free_port()
    with HostileAutopilot(port, "range_appears", hostile_after_s=0.0):
        vehicle = started(port, deck_height_m=0.5)  # altitude − deck: 6.5 m; the range: 7 m
        states = fly(vehicle, lambda v: v.counters()["setpoints"] > 60)
        assert vehicle.telemetry.range_m == pytest.approx(7.0)
        assert states[-1].x_v[0] == pytest.approx(7.0)
        assert not [k for k in vehicle.counters()["rejected"] if k.startswith("DISTANCE")]
        assert not vehicle.failed_safe
        vehicle.link.close()


def test_a_distance_sensor_reading_is_valid_only_within_its_own_limits():
    assert plausible_range_m(700, 10, 4000) == 7.0
    assert plausible_range_m(10, 10, 4000) == 0.1 and plausible_range_m(4000, 10, 4000) == 40.0
    assert plausible_range_m(9, 10, 4000) is None and plausible_range_m(4001, 10, 4000) is None
    assert plausible_range_m(0, 0, 0) is None  # a sensor that reports no limits


# ── strangers on the link ────────────────────────────────────────────────────────────────

@pytest.mark.realtime
def test_a_strangers_heartbeat_neither_retargets_the_link_nor_keeps_a_dead_autopilot_alive():
    port = free_port()
    # Silent 3 s after OFFBOARD: the vehicle must first have heard the OFFBOARD heartbeat (1 Hz),
    # which a loaded machine delayed past 1 s.
    with HostileAutopilot(port, "stranger_heartbeat") as autopilot:
        vehicle = started(port, heartbeat_timeout_s=1.5)
        assert vehicle.link.state.locked == (1, 1)
        fly(vehicle, lambda v: v.failed_safe, timeout_s=30)
        # The autopilot went silent while system 42 (ArduPilot) heartbeat at 10 Hz: the
        # heartbeat fail-safe still fired, and the link still speaks PX4 to system 1.
        assert vehicle.failed_safe.startswith("autopilot heartbeat lost"), vehicle.failed_safe
        assert vehicle.link.is_px4 and vehicle.link.master.target_system == 1
        assert vehicle.counters()["rejected"].get("stranger", 0) > 0
        assert vehicle.counters()["autopilot"] == [1, 1]
        fly(vehicle, lambda v: holds_sent(autopilot), timeout_s=10)
        assert {c[1] for c in autopilot.commands} == {1}  # every command addressed to it
        # No ArduPilot mode number went out: DO_SET_MODE carried PX4 main modes only.
        assert {c[3] for c in autopilot.received(mavlink.MAV_CMD_DO_SET_MODE)} <= {4.0, 6.0}
        vehicle.link.close()


@pytest.mark.realtime
def test_a_strangers_position_never_becomes_the_vehicles_state():
    port = free_port()
    with HostileAutopilot(port, "stranger_position", hostile_after_s=0.0):
        vehicle = started(port)
        # 80 more than the start-up already refused: the states are read while they arrive.
        before = vehicle.counters()["rejected"].get("stranger", 0)
        states = fly(vehicle, lambda v: v.counters()["rejected"].get("stranger", 0) > before + 80)
        assert max(s.x_v[0] for s in states) < 7.5  # the stranger says 20 m
        assert not vehicle.failed_safe
        vehicle.link.close()


@pytest.mark.realtime
def test_an_explicit_autopilot_sysid_ignores_every_other_autopilot():
    port = free_port()
    with HostileAutopilot(port, None, sysid=7):
        link = MavlinkLink(f"udpin:127.0.0.1:{port}", autopilot_sysid=8)
        with pytest.raises(MavlinkError, match="no autopilot HEARTBEAT within 2 s"):
            link.wait_heartbeat(2.0)
        assert link.state.locked is None and link.state.rejected["stranger"] > 0
        link.close()


def heartbeat_from(link: MavlinkLink, system: int, vehicle_type: int, autopilot: int):
    """A HEARTBEAT of (system, component 1) as ``link`` would decode it off the wire."""
    sender = mavlink.MAVLink(None, srcSystem=system, srcComponent=1)
    packet = sender.heartbeat_encode(vehicle_type, autopilot, 0, 0, 0).pack(sender)
    return link.master.mav.decode(bytearray(packet))


@pytest.mark.parametrize("role, vehicle_type, autopilot", [
    ("uav", mavlink.MAV_TYPE_SURFACE_BOAT, mavlink.MAV_AUTOPILOT_PX4),  # the USV's autopilot
    ("usv", mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4),  # the UAV's
    ("uav", mavlink.MAV_TYPE_CAMERA, mavlink.MAV_AUTOPILOT_PX4),
    ("uav", mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_GENERIC),  # neither PX4 nor AP
])
def test_the_link_locks_only_onto_an_autopilot_of_the_agents_vehicle_and_family(
        role, vehicle_type, autopilot):
    """Was: the first non-GCS heartbeat locked the link, so a UAV agent on a network that also
    carries the boat's autopilot could take the boat as its vehicle, and a GENERIC autopilot
    was driven with ArduPilot's mode numbers."""
    link = MavlinkLink(f"udpin:127.0.0.1:{free_port()}")
    MavlinkVehicle(role, CONFIG, link)
    own = mavlink.MAV_TYPE_QUADROTOR if role == "uav" else mavlink.MAV_TYPE_SURFACE_BOAT
    assert not link._note(heartbeat_from(link, 2, vehicle_type, autopilot), now=0.0)
    assert link.state.locked is None and link.state.rejected["stranger"] == 1
    assert link._note(heartbeat_from(link, 1, own, mavlink.MAV_AUTOPILOT_PX4), now=0.1)
    assert link.state.locked == (1, 1) and link.is_px4
    link.close()


def test_a_flood_on_the_link_cannot_keep_a_poll_from_returning():
    """Was: poll() drained until the socket was empty, so a sender faster than the parser
    (anyone can send to a UDP port) kept the control loop inside one poll for good."""
    link = MavlinkLink(f"udpin:127.0.0.1:{free_port()}")
    MavlinkVehicle("uav", CONFIG, link)
    endless = heartbeat_from(link, 42, mavlink.MAV_TYPE_SURFACE_BOAT, mavlink.MAV_AUTOPILOT_PX4)
    real_master = link.master

    class Flooded:  # the connection, with a stream of stranger messages that never ends
        def __getattr__(self, name):
            return getattr(real_master, name)

        def recv_match(self, blocking=False):
            return endless

    link.master = Flooded()
    assert link.poll() == [] and link.state.rejected["stranger"] == MAX_MESSAGES_PER_POLL
    assert link.state.rejected["flood"] == 1
    link.master = real_master
    link.close()


# ── the end of a flight ──────────────────────────────────────────────────────────────────

@pytest.mark.realtime
def test_land_is_commanded_after_a_plausible_touchdown():
    port = free_port()
    with HostileAutopilot(port, None, height_m=3.0, descent_mps=1.5) as autopilot:
        vehicle = started(port)
        fly(vehicle, lambda v: v.touched_down())
        vehicle.close("landed")
        assert wait_for(lambda: autopilot.received(mavlink.MAV_CMD_NAV_LAND))
        assert not holds_sent(autopilot)
        assert "LAND commanded (touchdown)" in vehicle.counters()["events"]


@pytest.mark.realtime
@pytest.mark.parametrize("hostility, reason", [("jump_to_pad", "landed"), (None, "error")])
def test_a_stop_without_a_real_touchdown_holds_instead_of_landing(hostility, reason):
    """A false "landed" (the fix jumped to the pad) and an error at 7 m both end in the hold."""
    port = free_port()
    with HostileAutopilot(port, hostility, hostile_after_s=0.0) as autopilot:
        vehicle = started(port)
        fly(vehicle, lambda v: v.counters()["setpoints"] > 10)
        assert not vehicle.touched_down()
        vehicle.close(reason)
        assert wait_for(lambda: holds_sent(autopilot))
        assert not autopilot.received(mavlink.MAV_CMD_NAV_LAND)
        assert f"hold commanded at stop ({reason})" in vehicle.counters()["events"]


@pytest.mark.realtime
def test_when_the_pilot_takes_back_control_the_agent_stops_and_never_requests_offboard_again():
    """Was: after the take-over, a switch out of OFFBOARD (the pilot's, to POSCTL) was undone
    within a second — the agent requested OFFBOARD again and the autopilot granted it."""
    port = free_port()
    with HostileAutopilot(port, None) as autopilot:
        vehicle = started(port)
        fly(vehicle, lambda v: v.counters()["setpoints"] > 30)
        requested = len(autopilot.received(mavlink.MAV_CMD_DO_SET_MODE))
        autopilot.mode = px4_custom_mode("POSCTL")
        fly(vehicle, lambda v: v.failed_safe, timeout_s=10)
        assert vehicle.failed_safe.startswith("autopilot left offboard control (now POSCTL)")
        sent = vehicle.counters()["setpoints"]
        deadline = time.monotonic() + 1.5  # the runner keeps stepping; nothing may go out
        fly(vehicle, lambda v: time.monotonic() > deadline)
        vehicle.close("duration")
        time.sleep(0.3)
        assert vehicle.counters()["setpoints"] == sent  # none after the release
        assert len(autopilot.received(mavlink.MAV_CMD_DO_SET_MODE)) == requested
        assert autopilot.mode == px4_custom_mode("POSCTL")
        assert not autopilot.received(mavlink.MAV_CMD_NAV_LAND)


@pytest.mark.realtime
def test_an_unwritable_log_is_refused_before_the_autopilot_is_taken_over(tmp_path):
    """Was: the agent took the autopilot into OFFBOARD, then failed on --log and exited
    without a hold, leaving it to the autopilot's offboard-loss timeout."""
    from dmpc_codegen.deploy.app import AgentSpec, build_runner
    from dmpc_codegen.errors import DmpcError
    not_a_folder = tmp_path / "file"
    not_a_folder.write_text("")
    port = free_port()
    with HostileAutopilot(port, None) as autopilot:
        spec = AgentSpec(role="uav", config_path="configs/scenarios/nominal.yaml",
                         backend="python", vehicle=f"mavlink:udpin:127.0.0.1:{port}",
                         log_path=str(not_a_folder / "uav.jsonl"), start_timeout_s=5.0,
                         listen=[f"tcp/127.0.0.1:{free_tcp_port()}"])
        with pytest.raises(DmpcError, match="^--log: cannot write to"):
            build_runner(spec)
        time.sleep(0.5)
        assert autopilot.offboard_at is None and not autopilot.commands


# ── MAVLink 2 signing ────────────────────────────────────────────────────────────────────

KEY = hashlib.sha256(b"a passphrase of at least sixteen bytes").digest()


@pytest.mark.realtime
def test_with_signing_an_unsigned_message_in_the_autopilots_name_is_refused():
    port = free_port()
    with HostileAutopilot(port, "unsigned", hostile_after_s=0.0, key=KEY):
        vehicle = MavlinkVehicle("uav", CONFIG, MavlinkLink(f"udpin:127.0.0.1:{port}",
                                                            signing_key=KEY))
        vehicle.start()  # the signed heartbeats and fixes are taken
        states = fly(vehicle, lambda v: v.counters()["rejected"].get("unsigned", 0) > 80)
        assert max(s.x_v[0] for s in states) < 7.5  # the unsigned fixes say 20 m
        assert not vehicle.failed_safe
        vehicle.link.close()


@pytest.mark.realtime
def test_vehicle_sim_signs_and_refuses_an_unsigned_agent():
    port = free_port()
    with Autopilot("uav", port, signing_key=KEY) as sim:
        vehicle = MavlinkVehicle("uav", CONFIG, MavlinkLink(f"udpin:127.0.0.1:{port}",
                                                            signing_key=KEY))
        vehicle.start()  # OFFBOARD granted: both ends sign and accept each other
        assert sim.stats.rejected == 0 and "unsigned" not in vehicle.counters()["rejected"]
        vehicle.link.close()
    port = free_port()
    with Autopilot("uav", port, signing_key=KEY) as sim, process_wide_mavlink_version():
        link = MavlinkLink(f"udpin:127.0.0.1:{port}")  # no key: heard, but not obeyed
        link.wait_heartbeat(10)
        assert wait_for(lambda: link.poll() is not None and sim.stats.rejected >= 3)
        link.set_mode(("OFFBOARD", None), 0)
        assert wait_for(lambda: sim.stats.rejected >= 4)
        assert mavlink.MAV_CMD_DO_SET_MODE not in link.state.acks
        link.close()


@contextlib.contextmanager
def process_wide_mavlink_version():
    """An unsigned pymavlink link that hears MAVLink 2 switches the whole process to it
    (MAVLINK20 and the dialect module); undo that for the tests after this one."""
    before = "MAVLINK20" in os.environ
    try:
        yield
    finally:
        if not before and os.environ.pop("MAVLINK20", None) is not None:
            mavutil.set_dialect(mavutil.current_dialect)


def signed_packets(port: int, key: bytes, count: int, timestamp: int | None = None) -> list:
    """``count`` signed HEARTBEATs of system 1 component 1 on signing link 0."""
    sender = open_connection(f"udpout:127.0.0.1:{port}", key, source_system=1,
                             source_component=1)
    sender.mav.signing.link_id = 0
    if timestamp is not None:
        sender.mav.signing.timestamp = timestamp
    packets = [bytearray(sender.mav.heartbeat_encode(
        mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0, 0).pack(sender.mav))
        for _ in range(count)]
    sender.close()
    return packets


def test_a_forged_signature_cannot_make_the_autopilots_genuine_messages_look_replayed():
    """One packet in the autopilot's name, signed with another key and stamped far in the
    future, used to set pymavlink's replay window for that stream: every genuine message
    after it was refused as old and the link fell into the stale-position hold."""
    port = free_port()
    receiver = open_connection(f"udpin:127.0.0.1:{port}", KEY)
    first, second = signed_packets(port, KEY, 2)
    forged, = signed_packets(port, hashlib.sha256(b"not the passphrase at all").digest(), 1,
                             timestamp=2**48 - 10)
    assert receiver.mav.decode(first).get_srcSystem() == 1
    with pytest.raises(MAVError2, match="Invalid signature"):
        receiver.mav.decode(forged)
    assert receiver.mav.decode(second).get_srcSystem() == 1
    # Replays stay refused: a stream's timestamps must increase.
    for replayed in (first, second):
        with pytest.raises(MAVError2, match="Invalid signature"):
            receiver.mav.decode(replayed)
    receiver.close()


def test_a_signing_passphrase_file_is_checked_naming_the_option(tmp_path):
    short, fifo = tmp_path / "short", tmp_path / "fifo"
    short.write_text("too short\n")
    os.mkfifo(fifo)  # no writer: reading it would block the start
    for path, message in [(tmp_path / "missing", "is not a readable regular file"),
                          (fifo, "is not a readable regular file"),
                          (short, "holds 9 bytes; a signing passphrase needs at least 16")]:
        with pytest.raises(MavlinkError, match=f"^--mavlink-key-file: {path} {message}"):
            read_signing_key(str(path), "--mavlink-key-file")
    good = tmp_path / "good"
    good.write_text("  3f9c2a7b1d4e8f6a0c5b\n")
    assert read_signing_key(str(good), "--mavlink-key-file") == \
        hashlib.sha256(b"3f9c2a7b1d4e8f6a0c5b").digest()


@pytest.mark.parametrize("passphrase", [b"two words of sixteen bytes", b"\x00" * 17,
                                        bytes(range(128, 160)), "pässphrase-über-16".encode()])
def test_a_signing_passphrase_mavproxy_cannot_be_given_is_refused(tmp_path, passphrase):
    """MAVProxy's `signing setup PASSPHRASE` hashes one ASCII word: a passphrase with a space,
    NULs or other bytes was accepted and gave the agent a key no autopilot could be set up
    with (the link then heard only "unsigned" messages)."""
    path = tmp_path / "key"
    path.write_bytes(passphrase)
    with pytest.raises(MavlinkError, match=f"^--mavlink-key-file: {path} is not one word of "
                                           "printable ASCII"):
        read_signing_key(str(path), "--mavlink-key-file")


# ── the deployed agents, end to end ──────────────────────────────────────────────────────

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "dmpc_codegen.cli"]


def footer(log: Path) -> dict:
    return json.loads(log.read_text().splitlines()[-1])


@pytest.mark.realtime
@pytest.mark.slow
@pytest.mark.parametrize("hostility", ["nan_fix", "huge_fix"])
def test_the_running_uav_agent_survives_a_hostile_fix_and_holds_instead_of_landing(
        tmp_path, hostility):
    """Was: a NaN fix crashed the agent ("theta.x0: entries must be finite", exit 2) and a
    1e30 fix read as "landed" at 7 m; both commanded LAND on the way out."""
    config = tmp_path / "n20.yaml"
    write_small_scenario(config, duration_s=6.0)
    uav_port, usv_port, zenoh = free_port(), free_port(), free_tcp_port()
    logs = {role: tmp_path / f"{role}.jsonl" for role in ("uav", "usv")}
    common = ["--config", str(config), "--backend", "python", "--start-timeout", "60"]
    procs = {
        "sim_usv": [*CLI, "vehicle-sim", "usv", "--mavlink", f"udpout:127.0.0.1:{usv_port}",
                    "--config", str(config), "--duration", "120", "--offboard-loss", "0.5"],
        "uav": [*CLI, "agent", "uav", *common, "--vehicle", f"mavlink:udpin:127.0.0.1:{uav_port}",
                "--log", str(logs["uav"]), "--listen", f"tcp/127.0.0.1:{zenoh}"],
        "usv": [*CLI, "agent", "usv", *common, "--vehicle", f"mavlink:udpin:127.0.0.1:{usv_port}",
                "--log", str(logs["usv"]), "--peer", f"tcp/127.0.0.1:{zenoh}"],
    }
    with HostileAutopilot(uav_port, hostility, hostile_after_s=None) as autopilot:
        running = {name: subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE,
                                          stderr=subprocess.STDOUT, text=True)
                   for name, cmd in procs.items()}
        try:
            # Hostile once the landing is under way (20 steps logged), not during the start.
            assert wait_for(lambda: logs["uav"].exists()
                            and logs["uav"].read_text().count('"step"') > 20, 120)
            autopilot.turn_hostile.set()
            out, _ = running["uav"].communicate(timeout=120)
            running["usv"].communicate(timeout=60)
        finally:
            for proc in running.values():
                if proc.poll() is None:
                    proc.kill()
                proc.communicate()
        assert running["uav"].returncode == 0, out
        end = footer(logs["uav"])
        assert end["stop_reason"] == "duration", (end["stop_reason"], out)
        vehicle = end["vehicle"]
        assert vehicle["failsafes"] == 1 and any("position data stale" in e
                                                 for e in vehicle["events"]), vehicle
        assert sum(n for k, n in vehicle["rejected"].items()
                   if k.startswith("LOCAL_POSITION_NED")) > 0
        assert holds_sent(autopilot) and not autopilot.received(mavlink.MAV_CMD_NAV_LAND)


def free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
