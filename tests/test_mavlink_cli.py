"""`vehicle-sim` and the agents' MAVLink options refuse bad input before the run: one line
naming the flag, exit status 2."""

from __future__ import annotations

from pathlib import Path

import pytest

from dmpc_codegen.deploy.app import AgentSpec
from dmpc_codegen.errors import DmpcError, OptionError
from dmpc_codegen.mavlink.link import MavlinkError, check_connection

from .helpers.cli import run_main

ROOT = Path(__file__).resolve().parents[1]
CONFIG = str(ROOT / "configs/scenarios/nominal.yaml")


@pytest.fixture
def vehicle_sim(monkeypatch):
    """`vehicle-sim uav --config CONFIG ARGS` in this process; starting the run fails the
    test: the options must be refused before it."""
    def started(*args, **kwargs):
        raise AssertionError("vehicle-sim started: the option was not refused")
    monkeypatch.setattr("dmpc_codegen.mavlink.autopilot_sim.SimAutopilot.run", started)
    return lambda *args: run_main("vehicle-sim", "uav", "--config", CONFIG, *args)


@pytest.mark.parametrize("args, error", [
    (["--mavlink", "udpout:127.0.0.1:14999", "--duration", "nan"],
     "--duration: must be a positive, finite number of seconds, got nan"),
    (["--mavlink", "udpout:127.0.0.1:14999", "--duration", "-1"],
     "--duration: must be a positive, finite number of seconds, got -1.0"),
    (["--mavlink", "udpout:127.0.0.1:14999", "--offboard-loss", "nan"],
     "--offboard-loss: must be a positive, finite number of seconds, got nan"),
    (["--mavlink", "udpout:127.0.0.1:99999"],
     "--mavlink udpout:127.0.0.1:99999: expected udpout:HOST:PORT with a port in 1..65535"),
    (["--mavlink", "udpout:256.1.1.1:9999"],
     "--mavlink udpout:256.1.1.1:9999: cannot resolve host '256.1.1.1'"),
    (["--mavlink", "udpout:127.0.0.1:14999", "--stats", "/no/such/dir/stats.json"],
     "--stats: directory /no/such/dir does not exist"),
])
def test_vehicle_sim_refuses_bad_options_before_the_run_in_one_line(vehicle_sim, args, error):
    result = vehicle_sim(*args)
    assert result.returncode == 2, result.stderr
    assert result.stderr.startswith(f"Error: {error}"), result.stderr
    assert len(result.stderr.splitlines()) == 1, result.stderr


@pytest.mark.parametrize("connection, error", [
    ("udpin:0.0.0.0:70000", "expected udpin:HOST:PORT with a port in 1..65535"),
    ("udpin:0.0.0.0:0", "expected udpin:HOST:PORT with a port in 1..65535"),
    ("udpout:127.0.0.1", "expected udpout:HOST:PORT"),
    ("tcp:256.1.1.1:5760", "cannot resolve host '256.1.1.1'"),
])
def test_a_mavlink_connection_string_is_checked_before_the_agent_builds_anything(
        connection, error):
    with pytest.raises(DmpcError, match=f"^--vehicle mavlink:{connection}: {error}"):
        AgentSpec(role="uav", config_path=CONFIG, vehicle=f"mavlink:{connection}")
    check_connection("/dev/ttyUSB0", "--vehicle mavlink:")  # a device: opening it tells


def test_the_agents_mavlink_signing_file_is_checked_before_the_agent_builds_anything(tmp_path):
    with pytest.raises(MavlinkError, match="^--mavlink-key-file: .* is not a readable"):
        AgentSpec(role="uav", config_path=CONFIG, vehicle="mavlink:udpin:0.0.0.0:14540",
                  mavlink_key_file=str(tmp_path / "missing"))


def test_a_bad_pad_lever_arm_is_refused_naming_the_flag_and_value_in_one_line():
    result = run_main("agent", "usv", "--config", CONFIG, "--vehicle",
                      "mavlink:udpin:127.0.0.1:14998", "--listen", "tcp/127.0.0.1:7447",
                      "--pad-lever-arm", "1,2")  # refused before anything is built or run
    assert result.returncode == 2, result.stderr
    assert result.stderr == ("Error: --pad-lever-arm: expected X,Y,Z (metres, each within "
                             "±100), got '1,2'\n")


@pytest.mark.parametrize("text", ["1,2,nan", "1,x,3", "0,0,101", "1,2,3,4"])
def test_a_pad_lever_arm_is_three_finite_metres_within_100(text):
    with pytest.raises(OptionError) as refused:
        AgentSpec(role="usv", config_path=CONFIG, vehicle="mavlink:udpin:0.0.0.0:14540",
                  pad_lever_arm=text)
    assert refused.value.option == "pad_lever_arm" and repr(text) in refused.value.reason
