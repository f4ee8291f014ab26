"""A full landing with both agents on MAVLink: each agent process talks to its own simulated
autopilot process over UDP on loopback, the agents to each other over Zenoh."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dmpc_codegen.config import load_config
from dmpc_codegen.mavlink.link import MavlinkLink, px4_custom_mode
from dmpc_codegen.sim.simulator import simulate

from .helpers.scenarios import write_small_scenario

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "dmpc_codegen.cli"]

pytestmark = [pytest.mark.realtime, pytest.mark.slow]


def free_port(kind=socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class MavlinkPair:
    """vehicle-sim uav/usv + agent uav/usv on --vehicle mavlink:…, all child processes."""

    def __init__(self, tmp_path: Path, config: str):
        self.tmp = tmp_path
        self.procs: dict[str, subprocess.Popen] = {}
        self.udp: dict[str, int] = {}
        zenoh = free_port()
        for role in ("uav", "usv"):
            udp = self.udp[role] = free_port(socket.SOCK_DGRAM)
            self.procs[f"sim_{role}"] = self._start(
                "vehicle-sim", role, "--mavlink", f"udpout:127.0.0.1:{udp}", "--config", config,
                "--duration", "60", "--offboard-loss", "0.5", "--stats", str(self.stats_path(role)))
            endpoint = (["--listen", f"tcp/127.0.0.1:{zenoh}"] if role == "uav"
                        else ["--peer", f"tcp/127.0.0.1:{zenoh}"])
            self.procs[role] = self._start(
                "agent", role, "--config", config, "--backend", "python",
                "--vehicle", f"mavlink:udpin:127.0.0.1:{udp}", "--log", str(self.log(role)),
                "--start-timeout", "30", *endpoint)

    def _start(self, *args) -> subprocess.Popen:
        return subprocess.Popen([*CLI, *args], cwd=ROOT, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)

    def log(self, role: str) -> Path:
        return self.tmp / f"{role}.jsonl"

    def stats_path(self, role: str) -> Path:
        return self.tmp / f"sim_{role}.json"

    def wait_agents(self, timeout=120.0) -> None:
        for role in ("uav", "usv"):
            out, _ = self.procs[role].communicate(timeout=timeout)
            assert self.procs[role].returncode == 0, f"{role} agent:\n{out}"

    def stop_sims(self) -> dict:
        stats = {}
        for role in ("uav", "usv"):
            proc = self.procs[f"sim_{role}"]
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
            proc.communicate(timeout=20)
            stats[role] = json.loads(self.stats_path(role).read_text())
        return stats

    def close(self) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.kill()
            proc.wait()


@pytest.fixture
def mavlink_pair(tmp_path):
    path = tmp_path / "n20.yaml"
    write_small_scenario(path, duration_s=20.0)
    pair = MavlinkPair(tmp_path, str(path))
    yield pair, str(path)
    pair.close()


def test_full_landing_on_mavlink_lands_like_the_simulator(mavlink_pair, tmp_path):
    pair, config = mavlink_pair
    pair.wait_agents()
    stats = pair.stop_sims()
    merged = tmp_path / "merged"
    result = subprocess.run([*CLI, "plot", "--merge", str(pair.log("uav")), str(pair.log("usv")),
                             "--out", str(merged)], cwd=ROOT, capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    summary = json.loads((merged / "summary.json").read_text())
    reference = simulate(load_config(config)).summary
    assert summary["landed"] and reference["landed"]
    assert summary["safety_violation_steps"] == 0
    # Not the same landing: telemetry is up to half a step old, and the USV's velocity
    # set-points act on that lagged velocity (measured here: 10.35 s against the simulator's
    # 10.3 s at N = 20; 11.8 s before the agents kept OFFBOARD alive through the handshake
    # and the start delay). Safe and landed is the claim; the time within 25 % (slow CI).
    assert abs(summary["landing_time_s"] - reference["landing_time_s"]) \
        < 0.25 * reference["landing_time_s"]
    assert any("LAND commanded" in text for _, text in stats["uav"]["events"])
    assert any("-> OFFBOARD" in text for _, text in stats["usv"]["events"])
    # A set-point reaches the autopilot within the step it is for (0.8 ms measured idle; the
    # bound is one sample period so that a loaded machine's scheduling cannot fail it).
    assert stats["uav"]["latency_ms"]["median"] < 1000 * load_config(config).sample_time
    # The UAV started from where the USV's autopilot said the boat was (handshake), which
    # is where the USV agent's own first row has it (it moves < 0.1 s + 0.5 s in between).
    start = json.loads(pair.log("uav").read_text().splitlines()[0])["peer_start_state"]
    usv_rows = (json.loads(line) for line in pair.log("usv").read_text().splitlines())
    usv_first = next(row for row in usv_rows if row["type"] == "step")
    assert abs(start[0] - usv_first["usv_x"]) < 1.0 and abs(start[1] - usv_first["usv_y"]) < 1.0
    print("bridge latency (set-point sent -> received by the simulated autopilot):",
          stats["uav"]["latency_ms"])


def test_killing_the_agent_makes_the_autopilot_failsafe_act(mavlink_pair):
    pair, _ = mavlink_pair
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # until the landing is under way
        if pair.log("uav").exists() and pair.log("uav").read_text().count('"step"') > 20:
            break
        time.sleep(0.1)
    pair.procs["uav"].kill()
    pair.procs["uav"].communicate()
    # Where the agent listened, the autopilot's heartbeats now report the failsafe's mode.
    listener = MavlinkLink(f"udpin:127.0.0.1:{pair.udp['uav']}")
    loiter, deadline = px4_custom_mode("AUTO", "LOITER"), time.monotonic() + 30
    while listener.state.custom_mode != loiter and time.monotonic() < deadline:
        listener.poll()
        time.sleep(0.05)
    listener.close()
    stats = pair.stop_sims()
    assert any("failsafe: no set-point" in text for _, text in stats["uav"]["events"]), stats
