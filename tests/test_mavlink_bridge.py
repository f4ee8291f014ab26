"""The MAVLink bridge against the simulated autopilot over UDP loopback (real pymavlink)."""

from __future__ import annotations

import socket
import time

import numpy as np
import pytest

from dmpc_codegen.config import load_config
from dmpc_codegen.mavlink.frames import swap_enu_ned
from dmpc_codegen.mavlink.link import MavlinkError, MavlinkLink, mavlink, px4_custom_mode
from dmpc_codegen.mavlink.setpoints import (UAV_ACCELERATION_MASK, USV_VELOCITY_MASK,
                                            uav_command, uav_setpoint, usv_setpoint)
from dmpc_codegen.mavlink.vehicle import MavlinkOptions, MavlinkVehicle

from .helpers.autopilot import Autopilot
from .helpers.cli import run_main
from .helpers.net import wait_for

CONFIG = load_config("configs/scenarios/nominal.yaml")


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# ── frames and set-points on known cases ──────────────────────────────────────────────────

def test_frame_conversion_on_known_cases():
    # 1 m east, 2 m north, 3 m up is 2 m north, 1 m east, 3 m *down* negated: (2, 1, -3).
    assert swap_enu_ned([1.0, 2.0, 3.0]).tolist() == [2.0, 1.0, -3.0]
    # A climb of 0.5 m/s (ENU +z) is v_z = -0.5 in NED; a velocity due east is NED y.
    assert swap_enu_ned([4.0, 0.0, 0.5]).tolist() == [0.0, 4.0, -0.5]
    assert swap_enu_ned([[1.0, 2.0], [3.0, 4.0]]).tolist() == [[2.0, 1.0], [4.0, 3.0]]
    v = np.array([0.3, -1.2, 7.0])
    assert np.array_equal(swap_enu_ned(swap_enu_ned(v)), v)
    with pytest.raises(ValueError):
        swap_enu_ned([1.0, 2.0, 3.0, 4.0])


def test_uav_setpoint_is_the_papers_vertical_speed_loop_in_ned():
    tau_w, k_w = 0.4, 1.0
    sp = uav_setpoint([1.0, -2.0, -0.3], climb_rate=-0.1, tau_w=tau_w, k_w=k_w)
    assert sp.type_mask == UAV_ACCELERATION_MASK == 3135
    # afx = north = a_y, afy = east = a_x; afz = −(k_w w_cmd − w)/τ_w = −(−0.3 + 0.1)/0.4 = 0.5.
    assert sp.acceleration == pytest.approx((-2.0, 1.0, 0.5))
    assert uav_command(sp, -0.1, tau_w, k_w) == pytest.approx([1.0, -2.0, -0.3])
    usv = usv_setpoint([1.5, 0.25])
    assert usv.type_mask == USV_VELOCITY_MASK == 3559 and usv.velocity == (0.25, 1.5, 0.0)


# ── the autopilot's offboard rules ───────────────────────────────────────────────────────

def test_offboard_is_refused_without_prior_setpoints():
    port = free_port()
    with Autopilot("uav", port) as sim:
        link = MavlinkLink(f"udpin:127.0.0.1:{port}")
        link.wait_heartbeat(10)
        link.set_mode(("OFFBOARD", None), 0)
        assert wait_for(lambda: link.poll() is not None
                        and mavlink.MAV_CMD_DO_SET_MODE in link.state.acks)
        assert link.state.acks[mavlink.MAV_CMD_DO_SET_MODE] == \
            mavlink.MAV_RESULT_TEMPORARILY_REJECTED
        assert sim.mode == px4_custom_mode("POSCTL")
        assert any("OFFBOARD refused" in text for _, text in sim.stats.events)
        link.close()


def test_agent_takes_over_in_flight_and_a_silent_agent_triggers_the_setpoint_failsafe():
    port = free_port()
    with Autopilot("uav", port, offboard_loss_s=0.5) as sim:
        vehicle = MavlinkVehicle("uav", CONFIG, MavlinkLink(f"udpin:127.0.0.1:{port}"))
        vehicle.start()  # streams neutral set-points until OFFBOARD is granted
        assert sim.mode == px4_custom_mode("OFFBOARD") and vehicle.engaged
        for k in range(10):
            vehicle.read_state(k)
            vehicle.apply(k, np.array([0.0, 0.0, -0.5]))
            time.sleep(CONFIG.sample_time)
        # The agent dies: no close(), no more set-points.
        assert wait_for(lambda: sim.mode == px4_custom_mode("AUTO", "LOITER"), 15)
        assert any("failsafe: no set-point" in text for _, text in sim.stats.events)
        vehicle.link.close()


def test_lost_autopilot_heartbeat_stops_the_agent_commanding():
    port = free_port()
    with Autopilot("uav", port) as sim:
        vehicle = MavlinkVehicle("uav", CONFIG, MavlinkLink(f"udpin:127.0.0.1:{port}"),
                                 MavlinkOptions(heartbeat_timeout_s=1.5))
        vehicle.start()
        sim.send_heartbeats = False
        sent_at_loss = None
        for k in range(80):
            vehicle.read_state(k)
            vehicle.apply(k, np.zeros(3))
            if vehicle.failed_safe and sent_at_loss is None:
                sent_at_loss = vehicle.counters()["setpoints"]
            time.sleep(CONFIG.sample_time)
        assert vehicle.failed_safe and "heartbeat lost" in vehicle.failed_safe
        assert vehicle.counters()["setpoints"] == sent_at_loss  # nothing sent after the loss
        assert vehicle.counters()["failsafes"] == 1
        # The hold request reached the autopilot (PX4: AUTO.LOITER).
        assert wait_for(lambda: sim.mode == px4_custom_mode("AUTO", "LOITER"), 15)
        vehicle.link.close()


def test_a_stop_in_the_air_holds_and_never_commands_land():
    port = free_port()
    with Autopilot("uav", port) as sim:
        vehicle = MavlinkVehicle("uav", CONFIG, MavlinkLink(f"udpin:127.0.0.1:{port}"))
        vehicle.start()
        assert vehicle.read_state(0).x_v[0] > 5.0
        vehicle.close("duration")
        assert wait_for(lambda: sim.mode == px4_custom_mode("AUTO", "LOITER"), 15)
        assert not any("LAND" in text for _, text in sim.stats.events)
        assert "hold commanded at stop (duration)" in vehicle.counters()["events"]


def test_usv_follows_its_velocity_setpoints():
    port = free_port()
    with Autopilot("usv", port) as sim:
        vehicle = MavlinkVehicle("usv", CONFIG, MavlinkLink(f"udpin:127.0.0.1:{port}"))
        vehicle.start()
        for k in range(40):
            vehicle.read_state(k)
            vehicle.apply(k, np.array([1.0, 0.0]))  # accelerate east at 1 m/s²
            time.sleep(CONFIG.sample_time)
        # The autopilot reaches each velocity set-point in one plant step (model inverse):
        # once its thread has applied the last one, the boat moves at exactly that velocity.
        def velocity_error() -> float:
            target = swap_enu_ned(sim.setpoint.velocity[:2])  # NED ──► ENU
            return float(np.abs(sim.vehicle.true_state().x_b[2:4] - target).max())

        assert wait_for(lambda: velocity_error() < 1e-3, 10), velocity_error()
        target = swap_enu_ned(sim.setpoint.velocity[:2])
        assert target[0] > 0.5 and abs(target[1]) < 1e-6


def test_start_state_reports_the_vehicle_and_standby_keeps_offboard_through_the_handshake():
    port = free_port()
    # A 1 s set-point timeout against the 0.1 s HELLO period: only a 1 s stall of this
    # thread (not a loaded machine's scheduling) could trip it.
    with Autopilot("usv", port, offboard_loss_s=1.0) as sim:
        vehicle = MavlinkVehicle("usv", CONFIG, MavlinkLink(f"udpin:127.0.0.1:{port}"))
        vehicle.start()
        deadline = time.monotonic() + 4.0  # 4 × the set-point timeout, at the HELLO period
        while time.monotonic() < deadline:
            vehicle.standby()  # what the runner calls with every HELLO and until the start
            state = vehicle.start_state()
            time.sleep(0.1)
        assert sim.mode == px4_custom_mode("OFFBOARD") and not vehicle.failed_safe
        assert not any("failsafe" in text for _, text in sim.stats.events)
        # x_b in ENU, as the autopilot's LOCAL_POSITION_NED (float32, ≤ 2 telemetry periods old).
        true = sim.vehicle.true_state().x_b
        assert state.shape == (4,)
        assert state[:2] == pytest.approx(true[:2], abs=0.05)
        vehicle.link.close()


def test_review_a_serial_autopilot_path_opens_or_is_a_one_line_error(tmp_path):
    """`--vehicle mavlink:/dev/ttyUSB0` (the serial link of a real drone) died with
    ModuleNotFoundError: pyserial was not a dependency; `vehicle-sim --mavlink` with a bad
    connection printed a traceback."""
    device = str(tmp_path / "no-such-tty")
    with pytest.raises(MavlinkError, match=f"^--vehicle mavlink:{device}: cannot open .*could "
                                           "not open port"):
        MavlinkLink(device)
    result = run_main("vehicle-sim", "uav", "--mavlink", device)
    assert result.returncode == 2, result.stderr
    assert result.stderr.startswith(f"Error: --mavlink {device}: cannot open (")
    assert len(result.stderr.splitlines()) == 1
