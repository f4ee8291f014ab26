"""Deployment parts without processes: vehicle interface, stale-plan guard, faults, log reading."""

import json
import os
import subprocess
import sys
import threading
import time
from collections import deque

import click
import numpy as np
import pytest
from click.testing import CliRunner

from dmpc_codegen.agents import StepOutput, UAVMeasurement
from dmpc_codegen.backends import solver_factory
from dmpc_codegen.cli.common import options_named_by_flags
from dmpc_codegen.config import config_from_dict
from dmpc_codegen.agents.guard import StaleGuard
from dmpc_codegen.agents.messages import TrajectoryMessage
from dmpc_codegen.deploy.admission import Decoder, expectation_for
from dmpc_codegen.deploy.app import KEY_FILE_ENV, read_link_key
from dmpc_codegen.deploy.codec import Encoder, Hello, Start
from dmpc_codegen.deploy.handshake import Handshake, HandshakeError, HandshakeOptions
from dmpc_codegen.deploy.log import AgentLog
from dmpc_codegen.deploy.runner import LOG_FORMAT, config_digest
from dmpc_codegen.deploy.transport import FaultInjector, check_endpoint, parse_drop_window
from dmpc_codegen.plants import simulated_uav, simulated_usv
from dmpc_codegen.errors import ConfigError, DmpcError, OptionError
from dmpc_codegen.plants import UAVPlant, USVPlant

CONFIG = config_from_dict({"horizon": 20, "outer_horizon": 20, "inner_horizon": 10})


def test_simulated_vehicles_follow_the_plant_and_hold_commands_through_skipped_steps():
    uav, usv = simulated_uav(CONFIG), simulated_usv(CONFIG)
    uav_plant, usv_plant = UAVPlant(CONFIG), USVPlant(CONFIG)
    commands = [(np.array([1.0, -0.5, -0.3]), np.array([0.5, 0.2])),
                (np.array([0.0, 0.5, 0.3]), np.array([-0.5, 0.0]))]
    for k, (c_uav, c_usv) in enumerate(commands):
        uav.read_state(k), usv.read_state(k)
        uav.apply(k, c_uav)
        usv.apply(k, c_usv)
        uav_plant.step(c_uav), usv_plant.step(c_usv)
    # Step 2 is skipped by the loop: the vehicle holds the last command through it.
    uav_plant.step(commands[-1][0]), usv_plant.step(commands[-1][1])
    m = uav.read_state(4 - 1)
    assert np.allclose(m.x_h, uav_plant.state.x_h) and np.allclose(m.x_v, uav_plant.state.x_v)
    assert np.allclose(usv.read_state(3).x_b, usv_plant.state.x_b)
    with pytest.raises(ValueError):
        usv.read_state(1)


def test_guard_climbs_to_the_safe_height_only_when_the_plan_is_stale():
    guard = StaleGuard(CONFIG, solver_factory("python", CONFIG), "distributed")
    assert guard.after_steps == 20
    low = UAVMeasurement(np.zeros(4), np.array([2.0, -0.5]))
    descend = StepOutput(np.array([0.1, 0.2, -1.0]), [], (0.0, 0.0), {})
    out, active = guard(30, low, descend, last_contact_step=15)
    assert not active and out is descend
    out, active = guard(30, low, descend, last_contact_step=5)
    assert active and out.command[2] > 0.5  # climbs, as fast as allowed
    assert np.array_equal(out.command[:2], descend.command[:2])
    high = UAVMeasurement(np.zeros(4), np.array([6.0, 0.0]))
    out, _ = guard(30, high, descend, last_contact_step=5)
    assert abs(out.command[2]) < 0.05  # above h_s: holds
    long = config_from_dict({"horizon": 100})
    assert StaleGuard(long, solver_factory("python", long), "distributed").after_steps == 20


def test_fault_injection_windows_and_loss():
    faults = FaultInjector(0.05, [(1.0, 0.5)], 0.0)
    assert [faults.verdict(k) for k in (19, 20, 29, 30)] == [None, "window", "window", None]
    lossy = FaultInjector(0.05, [], 0.3, seed=1)
    lost = sum(lossy.verdict(k) == "loss" for k in range(2000))
    assert 500 < lost < 700
    assert parse_drop_window("4:2.5") == (4.0, 2.5)
    for bad in ("4", "a:b", "-1:2"):
        with pytest.raises(DmpcError, match="--drop-window"):
            parse_drop_window(bad)
    with pytest.raises(DmpcError, match="--loss"):
        FaultInjector(0.05, [], 1.5)
    assert check_endpoint("tcp/127.0.0.1:7447", "--peer")
    for bad in ("tcp/127.0.0.1", "127.0.0.1:7447", "tcp/host:99999", "http/h:1"):
        with pytest.raises(DmpcError, match="--peer"):
            check_endpoint(bad, "--peer")


def test_config_digest_ignores_comms_but_not_the_problem():
    other_comms = config_from_dict({"horizon": 20, "outer_horizon": 20, "inner_horizon": 10,
                                    "comms": {"loss_probability": 0.5}})
    assert config_digest(CONFIG, "distributed") == config_digest(other_comms, "distributed")
    assert config_digest(CONFIG, "distributed") != config_digest(CONFIG, "cascade")
    longer = config_from_dict({"horizon": 30, "outer_horizon": 20, "inner_horizon": 10})
    assert config_digest(CONFIG, "distributed") != config_digest(longer, "distributed")


def test_a_log_cut_mid_line_is_still_readable(tmp_path):
    path = tmp_path / "usv.jsonl"
    header = {"type": "header", "format": LOG_FORMAT, "role": "usv"}
    rows = [{"type": "step", "step": k} for k in range(3)]
    text = "\n".join(json.dumps(r) for r in [header, *rows]) + '\n{"type": "step", "st'
    path.write_text(text)
    log = AgentLog.read(path)
    assert [r["step"] for r in log.rows] == [0, 1, 2] and log.footer is None
    (tmp_path / "empty.jsonl").write_text("")
    with pytest.raises(DmpcError, match="not an agent log"):
        AgentLog.read(tmp_path / "empty.jsonl")


def test_guard_threshold_errors_name_their_source():
    solvers = solver_factory("python", CONFIG)
    with pytest.raises(OptionError, match=r"^guard_after_steps: must cover at least 2 steps") as info:
        StaleGuard(CONFIG, solvers, "distributed", 1, "guard_after_steps")
    assert not isinstance(info.value, ConfigError)
    # Long enough for the config's algorithm (distributed), too short for the cascade's c.
    short = config_from_dict({"horizon": 20, "outer_horizon": 20, "inner_horizon": 10,
                              "safety": {"stale_guard_s": 0.1}})
    with pytest.raises(ConfigError, match=r"^safety\.stale_guard_s: must cover"):
        StaleGuard(short, solver_factory("python", short), "cascade")


def test_the_cli_names_a_refused_field_by_its_flag():
    @click.command()
    @click.option("--start-timeout", "start_timeout_s", type=float)
    def command(start_timeout_s):
        with options_named_by_flags():
            raise OptionError("start_timeout_s", f"must be positive, got {start_timeout_s}")

    result = CliRunner().invoke(command, ["--start-timeout", "-1"])
    assert isinstance(result.exception, DmpcError)
    assert str(result.exception) == "--start-timeout: must be positive, got -1.0"


def test_link_key_file_and_environment(tmp_path, monkeypatch):
    monkeypatch.delenv(KEY_FILE_ENV, raising=False)
    assert read_link_key(None) is None
    key = tmp_path / "link.key"
    key.write_text("00112233445566778899aabbccddeeff\n")
    assert read_link_key(str(key)) == b"00112233445566778899aabbccddeeff"
    monkeypatch.setenv(KEY_FILE_ENV, str(key))
    assert read_link_key(None) == b"00112233445566778899aabbccddeeff"
    key.write_text("short")
    with pytest.raises(OptionError, match=r"^key_file: .* holds 5 bytes"):
        read_link_key(str(key))
    with pytest.raises(OptionError, match=r"^key_file: cannot read"):
        read_link_key(str(tmp_path / "missing.key"))


def test_a_key_file_that_is_not_a_regular_file_is_refused_at_once(tmp_path):
    """A FIFO with no writer must not block the agent (before --start-timeout can run): the
    key is read in a child process so that a blocking read fails the test instead of hanging it."""
    fifo = tmp_path / "link.key"
    os.mkfifo(fifo)
    code = ("import sys; from dmpc_codegen.deploy.app import read_link_key\n"
            "from dmpc_codegen.errors import DmpcError\n"
            "for p in sys.argv[1:]:\n"
            "    try: read_link_key(p)\n"
            "    except DmpcError as e: print(e)\n")
    try:
        result = subprocess.run([sys.executable, "-c", code, str(fifo), str(tmp_path), "/dev/zero"],
                                capture_output=True, text=True, timeout=30)
    except subprocess.TimeoutExpired:
        pytest.fail("reading a FIFO key file blocked")
    assert result.stdout.splitlines() == [
        f"key_file: {fifo} is not a regular file (a FIFO)",
        f"key_file: {tmp_path} is not a regular file (a directory)",
        "key_file: /dev/zero is not a regular file (a character device)"], result.stderr


class _QueueTransport:
    """One direction-pair of in-memory queues standing in for the Zenoh transport."""

    def __init__(self, role, inbox, outbox):
        self.role, self.peer = role, "usv" if role == "uav" else "uav"
        self.inbox, self.outbox = inbox, outbox

    def send_control(self, data):
        self.outbox.append((time.time(), data))

    def receive(self):
        items = list(self.inbox)
        self.inbox.clear()
        return items


def _handshake(role, link, instance, config=CONFIG, algorithm="distributed", timeout=5.0,
               state=None, start_delay=0.1):
    encoder = Encoder(role, session=instance if role == "uav" else 0)
    decoder = Decoder(expectation_for(role, config, algorithm))
    initial = {"uav": CONFIG.initial.x_h, "usv": CONFIG.initial.x_b}[role]
    own_state = initial if state is None else (lambda: state)
    return Handshake(role, config_digest(config, algorithm), algorithm, link, encoder, decoder,
                     instance, HandshakeOptions(start_timeout_s=timeout, start_delay_s=start_delay),
                     own_state)


def test_handshake_agrees_on_the_uav_session_and_start_and_exchanges_the_start_states():
    up, down = deque(), deque()
    x_h, x_b = np.array([-30.0, 12.5, 1.0, -0.5]), np.array([4.0, -3.0, 0.25, 0.75])
    # A 1 s start delay: the USV's t0 must be the UAV's (the remaining delay it was sent),
    # not 1 s early or late, whatever the delivery took on a loaded machine.
    uav = _handshake("uav", _QueueTransport("uav", up, down), 0x1111, state=x_h, start_delay=1.0)
    usv = _handshake("usv", _QueueTransport("usv", down, up), 0x2222, state=x_b, start_delay=1.0)
    results = {}
    threads = [threading.Thread(target=lambda h=h, r=r: results.__setitem__(r, h.run()))
               for r, h in (("uav", uav), ("usv", usv))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(20)
    assert set(results) == {"uav", "usv"}, "a handshake failed (see the thread's traceback)"
    # The UAV sent START at once on admission, not one HELLO period later.
    assert uav.starts_sent >= 1
    assert results["uav"].session == results["usv"].session == 0x1111
    assert results["uav"].peer_instance == 0x2222 and results["usv"].peer_instance == 0x1111
    assert 0 <= results["usv"].t0 - results["uav"].t0 < 0.5
    # Each side learns the other's vehicle state, not the config's initial.* (wire v3).
    assert results["uav"].peer_state.tolist() == x_b.tolist()
    assert results["usv"].peer_state.tolist() == x_h.tolist()


def test_a_non_finite_start_state_is_rejected_as_such():
    hello = Encoder("usv").control(Hello(config_digest(CONFIG, "distributed"), "distributed",
                                         7, (0.0, float("nan"), 0.0, 0.0)))
    decoder = Decoder(expectation_for("uav", CONFIG, "distributed"))
    assert decoder.accept(hello) is None and decoder.counters["non_finite"] == 1


@pytest.mark.parametrize("state", [(1e300, 0.0, 0.0, 0.0), (0.0, -2e4, 0.0, 0.0),
                                   (0.0, 0.0, 0.0, 1e3)])
def test_review_a_start_state_beyond_the_config_bounds_is_refused_not_assumed(state):
    """A forged or garbled HELLO/START with a finite but absurd state (beyond |p| <= 1e4 m,
    |v| <= 100 m/s, the bounds initial.* must meet) was admitted and the peer planned
    against it."""
    digest = config_digest(CONFIG, "distributed")
    hello = Encoder("usv").control(Hello(digest, "distributed", 7, state))
    decoder = Decoder(expectation_for("uav", CONFIG, "distributed"))
    assert decoder.accept(hello) is None and decoder.counters["out_of_range"] == 1
    start = Encoder("uav", session=0x1111).control(Start(0.5, 7, state))
    usv = Decoder(expectation_for("usv", CONFIG, "distributed"))
    assert usv.accept(start) is None and usv.counters["out_of_range"] == 1
    inside = (1e4, -1e4, 100.0, -100.0)  # the bounds themselves are valid states
    assert Decoder(expectation_for("uav", CONFIG, "distributed")).accept(
        Encoder("usv").control(Hello(digest, "distributed", 7, inside))).message.state == inside


@pytest.mark.parametrize("state, reason", [((float("nan"), 0.0, 0.0, 0.0), "non_finite"),
                                           ((5e4, 0.0, 0.0, 0.0), "out_of_range")])
def test_review_a_peer_whose_start_state_is_refused_is_named_not_called_unheard(state, reason):
    """A USV whose vehicle reports an unusable start state: every HELLO is refused, and the
    UAV said "no USV agent heard (check --peer/--listen)" — the wrong fix to look for."""
    usv = Encoder("usv").control(Hello(config_digest(CONFIG, "distributed"), "distributed", 7,
                                       state))
    inbox = deque([(0.0, usv)] * 3)
    with pytest.raises(HandshakeError, match=rf"^the USV agent's start state is refused "
                                             rf"\({reason}, 3 frame\(s\)\): its vehicle reports"):
        _handshake("uav", _QueueTransport("uav", inbox, deque()), 0x3333, timeout=0.5).run()


def test_a_restarted_uav_finds_the_usv_in_another_session():
    inbox = deque([(0.0, Encoder("usv", session=0x1111).encode(
        TrajectoryMessage("usv", 40, np.zeros((21, 4)))))])
    restarted = _handshake("uav", _QueueTransport("uav", inbox, deque()), 0x3333)
    with pytest.raises(HandshakeError, match="already in another session .0x00001111."):
        restarted.run()


def test_a_restarted_usv_finds_the_uav_in_another_session():
    running = Encoder("uav", session=0x1111)
    data = deque([(0.0, running.encode(TrajectoryMessage("uav", 40, np.zeros((21, 4)))))])
    with pytest.raises(HandshakeError, match="already in another session"):
        _handshake("usv", _QueueTransport("usv", data, deque()), 0x4444).run()
    start = deque([(0.0, running.control(Start(0.2, 0x2222, (0.0,) * 4)))])
    with pytest.raises(HandshakeError, match="admitted another USV agent"):
        _handshake("usv", _QueueTransport("usv", start, deque()), 0x4444).run()


@pytest.mark.parametrize("other", [{"world": {"seed": 5}}, {"seed": 5}])
def test_a_peer_flying_another_world_seed_is_told_the_world_differs(other):
    """Both agents must see one sea: a world seed (world.seed, or seed when it is null) is
    in the digest, so the message names the world and its seed among what differs."""
    theirs = config_from_dict({**CONFIG.to_dict(), **other})
    assert config_digest(theirs, "distributed") != config_digest(CONFIG, "distributed")
    hello = Encoder("usv").control(Hello(config_digest(theirs, "distributed"), "distributed", 7,
                                         (0.0,) * 4))
    uav = _handshake("uav", _QueueTransport("uav", deque([(0.0, hello)]), deque()), 0x1111)
    with pytest.raises(HandshakeError, match="^config differs: .*the world — its settings or "
                                             "its seed, world.seed or seed when world.seed"):
        uav.run()


def test_the_agent_that_sees_another_config_tells_its_peer():
    to_usv = deque()
    other = config_from_dict({"horizon": 30, "outer_horizon": 20, "inner_horizon": 10})
    hello = Encoder("usv").control(Hello(config_digest(other, "distributed"), "distributed", 7,
                                         (0.0,) * 4))
    uav = _handshake("uav", _QueueTransport("uav", deque([(0.0, hello)]), to_usv), 0x1111)
    with pytest.raises(HandshakeError, match="^config differs: the USV agent runs another"):
        uav.run()
    usv = _handshake("usv", _QueueTransport("usv", to_usv, deque()), 0x2222, config=other)
    with pytest.raises(HandshakeError, match="^config differs: the UAV agent runs another"):
        usv.run()
