"""A deployed agent's plans and live view: plan records in its log (one per step), their
export to MCAP as 3-D plan lines, and ``agent --foxglove`` serving its own channels."""

import json
import re
import socket
import subprocess
import time
import sys
from collections import deque
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from dmpc_codegen.agents import make_agent
from dmpc_codegen.backends import solver_factory
from dmpc_codegen.config import config_from_dict
from dmpc_codegen.deploy.log import plan_of_record, plan_record
from dmpc_codegen.deploy.log import AgentLog, LogError
from dmpc_codegen.deploy.runner import LOG_FORMAT, AgentRunner, RunOptions
from dmpc_codegen.plants import simulated_vehicle
from dmpc_codegen.export.channels import step_ns
from dmpc_codegen.export.deployed import load_deployed
from dmpc_codegen.export.live import AgentFeed, LiveView
from dmpc_codegen.export.mcap_file import export_mcap
from dmpc_codegen.export.probe import Probe

from .helpers.cli import agent_refusing_to_build
from .helpers.memory_transport import MemoryTransport
from .helpers.net import connect, free_port
from .helpers.runners import run_together

ROOT = Path(__file__).resolve().parents[1]
ROLES = ("uav", "usv")
SETTINGS = {"horizon": 10, "outer_horizon": 10, "inner_horizon": 5, "duration_s": 1.5}


def run_pair(tmp_path, algorithm="distributed", observers=None) -> dict:
    """Both agents' runners in threads over memory links; {role: log path}."""
    config = config_from_dict(SETTINGS)
    solvers = solver_factory("python", config)
    up, down = deque(), deque()
    links = {"uav": MemoryTransport("uav", down, up), "usv": MemoryTransport("usv", up, down)}
    logs = {role: tmp_path / f"{role}.jsonl" for role in ROLES}
    runners = {role: AgentRunner(role, config, algorithm, "python",
                                 make_agent(role, config, solvers, algorithm, realtime=True),
                                 simulated_vehicle(role, config), links[role], logs[role],
                                 RunOptions(start_timeout_s=60.0, start_delay_s=0.2),
                                 observer=(observers or {}).get(role))
               for role in ROLES}
    run_together(list(runners.values()))
    return logs


def records(path: Path, kind: str) -> list[dict]:
    return [r for r in map(json.loads, path.read_text().splitlines()) if r["type"] == kind]


def plan_lines(path: Path, topic: str) -> list[tuple[int, np.ndarray]]:
    """(log time, points) of every plan line on ``topic`` of an MCAP file."""
    lines = []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, _, message, decoded in reader.iter_decoded_messages(topics=[topic]):
            (entity,) = decoded.entities
            lines.append((message.log_time,
                          np.array([[p.x, p.y, p.z] for p in entity.lines[0].points])))
    return lines


def test_plan_record_round_trip_and_bad_records():
    points = np.array([[1.23456789, -2.0, np.nan], [3.0, 4.0, 5.00004999]])
    record = plan_record(7, 6, points)
    assert json.loads(json.dumps(record, allow_nan=False)) == record  # standard JSON: no NaN
    step, start, back = plan_of_record(record)
    assert (step, start) == (7, 6)
    np.testing.assert_array_equal(back, [[1.2346, -2.0, np.nan], [3.0, 4.0, 5.0]])
    for bad, message in (({**record, "start": "6"}, "integer 'start'"),
                         ({**record, "xyz": [[1.0, 2.0]]}, "'xyz' is not a list"),
                         ({**record, "xyz": []}, "'xyz' is not a list")):
        with pytest.raises(ValueError, match=message):
            plan_of_record(bad)


def test_deployed_logs_hold_one_plan_per_step_and_export_them_as_3d_lines(tmp_path):
    logs = run_pair(tmp_path)
    config = load_config_of(logs["uav"])
    plans = {}
    for role in ROLES:
        steps = [r["step"] for r in records(logs[role], "step")]
        plans[role] = records(logs[role], "plan")
        # Algorithm 2: a plan at every step that commanded; the final state row has none.
        assert [p["step"] for p in plans[role]] == steps[:-1] == [p["start"] for p in plans[role]]
        assert all(len(p["xyz"]) == config.horizon + 1 for p in plans[role])
    # The USV plans no height; the UAV's plan carries its vertical plan's, from h now.
    assert all(z is None for p in plans["usv"] for _, _, z in p["xyz"])
    first_row = records(logs["uav"], "step")[0]
    assert plans["uav"][0]["xyz"][0][2] == pytest.approx(first_row["uav_h"], abs=1e-3)

    run = load_deployed(logs["uav"], logs["usv"])
    out = export_mcap(run, tmp_path / "deployed.mcap")
    merged_steps = [int(r["step"]) for r in run.rows][:-1]  # the final row has no plan
    for role in ROLES:
        lines = plan_lines(out, f"/plan/{role}")
        # One line per merged step: the plan in force, i.e. the newest logged at or before
        # it (a step the agent's loop skipped shows its previous plan).
        assert [t for t, _ in lines] == [step_ns(k, config.sample_time) for k in merged_steps]
        if role == "uav":  # the merged rows are the UAV's: each of its plans drawn once
            assert [p["step"] for p in plans[role]] == merged_steps
        for k, (_, points) in zip(merged_steps, lines):
            record = [p for p in plans[role] if p["step"] <= k][-1]
            logged = np.array(record["xyz"], dtype=float).astype(np.float32).astype(float)
            np.testing.assert_array_equal(points[:, :2], logged[:, :2])
            if role == "uav":  # in 3-D: the logged heights (calm sea: the pad at z = 0)
                np.testing.assert_array_equal(points[:, 2], logged[:, 2])


def test_cascade_agents_log_a_plan_every_outer_period(tmp_path):
    logs = run_pair(tmp_path, algorithm="cascade")
    config = load_config_of(logs["uav"])
    for role in ROLES:
        steps = [r["step"] for r in records(logs[role], "step")][:-1]
        plans = records(logs[role], "plan")
        assert [p["step"] for p in plans] == [k for k in steps if k % config.outer_period == 0]
    heights = [np.array(p["xyz"], dtype=float)[:, 2] for p in records(logs["uav"], "plan")]
    assert all(np.isfinite(h).all() for h in heights)


def load_config_of(log: Path):
    return config_from_dict(records(log, "header")[0]["config"])


def until_final(probe: Probe, topics, final_stamp: int, timeout: float = 60.0) -> bool:
    """True once every topic holds a message stamped with the run's final step."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if all(any(t == final_stamp for t, _ in probe.received[topic]) for topic in topics):
            return True
        time.sleep(0.02)
    return False


def state_messages(probe: Probe, topic: str) -> list[dict]:
    return [json.loads(p) for _, p in probe.received[topic]]


@pytest.mark.realtime
def test_agent_feed_serves_the_agents_own_channels_live(tmp_path):
    view = LiveView(config_from_dict(SETTINGS), port=0, deploy=True)
    try:
        topics = {"/uav/state", "/deploy/uav", "/plan/uav", "/tf", "/usv/state", "/scene"}
        probe = Probe(view.port, topics)
        try:
            logs = run_pair(tmp_path, observers={"uav": AgentFeed(view, "uav")})
            rows = records(logs["uav"], "step")
            final = step_ns(rows[-1]["step"], view.config.sample_time)
            assert until_final(probe, ("/uav/state", "/plan/uav", "/tf"), final)
        finally:
            view.close()
            probe.close()
    except BaseException:
        view.process.kill()
        raise
    # The server takes each channel's subscription in its own time, so a loaded machine may
    # cost a channel its first rows; what arrives is the run's rows to the end, none missing.
    states = state_messages(probe, "/uav/state")
    assert len(states) >= len(rows) // 2
    tail = rows[len(rows) - len(states):]
    assert [s["h"] for s in states] == [r["uav_h"] for r in tail]
    assert [t for t, _ in probe.received["/uav/state"]] == [
        step_ns(r["step"], view.config.sample_time) for r in tail]
    deploy = [d["plan_age"] for d in state_messages(probe, "/deploy/uav")]
    ages = [r["plan_age"] for r in rows if "plan_age" in r]
    assert deploy and deploy == ages[len(ages) - len(deploy):]
    assert not probe.received["/usv/state"]  # the UAV agent serves its own channels only
    assert probe.received["/scene"]


@pytest.mark.realtime
def test_agent_foxglove_serves_the_deployed_uav_live(tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(f"extends: {ROOT}/configs/scenarios/nominal.yaml\nhorizon: 20\n"
                        "duration_s: 3.0\n")
    zenoh, port = free_port(), free_port()
    logs = {role: tmp_path / f"{role}.jsonl" for role in ROLES}
    procs = {}
    for role, endpoint, extra in (
            ("uav", ["--listen", f"tcp/127.0.0.1:{zenoh}"], ["--foxglove", "--foxglove-port",
                                                             str(port)]),
            ("usv", ["--peer", f"tcp/127.0.0.1:{zenoh}"], [])):
        cmd = [sys.executable, "-m", "dmpc_codegen.cli", "agent", role, "--config",
               str(scenario), "--backend", "python", "--log", str(logs[role]),
               "--start-timeout", "60", *endpoint, *extra]
        procs[role] = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE,
                                       stderr=subprocess.STDOUT, text=True)
    try:
        probe = connect(port, {"/uav/state", "/plan/uav", "/deploy/uav"}, timeout=90)
        outputs = {role: p.communicate(timeout=120)[0] for role, p in procs.items()}
        probe.close()
    finally:
        for p in procs.values():
            p.kill()
    for role, p in procs.items():
        assert p.returncode == 0, f"{role}: {outputs[role]}"
    assert f"ws://localhost:{port}" in outputs["uav"]
    rows = records(logs["uav"], "step")
    states = probe.received["/uav/state"]
    # Joined while the agent started: it sees the run to the final row, in time order.
    assert states and json.loads(states[-1][1])["h"] == rows[-1]["uav_h"]
    assert [t for t, _ in states] == sorted(t for t, _ in states)
    assert probe.received["/plan/uav"] and probe.received["/deploy/uav"]
    assert len(records(logs["uav"], "plan")) == len(rows) - 1


def test_agent_foxglove_port_in_use_is_a_one_line_error(tmp_path, monkeypatch):
    agent = agent_refusing_to_build(monkeypatch)  # the view starts before anything is built
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        result = agent("uav", "--config", str(ROOT / "configs/scenarios/nominal.yaml"),
                       "--backend", "python", "--listen", f"tcp/127.0.0.1:{free_port()}",
                       "--log", str(tmp_path / "uav.jsonl"), "--foxglove", "--foxglove-port",
                       str(port))
    assert result.returncode == 2
    assert result.stderr.startswith(f"Error: --foxglove-port: cannot serve on 127.0.0.1:{port} ")
    assert len(result.stderr.splitlines()) == 1 and not (tmp_path / "uav.jsonl").exists()


@pytest.mark.parametrize("record, message", [
    ({"type": "plan", "step": 0, "xyz": [[0.0, 0.0, None]]}, "integer 'start'"),
    ({"type": "plan", "step": 0, "start": 0, "xyz": [[0.0, "a", 1.0]]}, "'xyz' is not a list"),
])
def test_a_damaged_plan_record_is_refused_naming_its_line(tmp_path, record, message):
    path = tmp_path / "uav.jsonl"
    lines = [{"type": "header", "format": LOG_FORMAT, "role": "uav"},
             {"type": "step", "step": 0}, record, {"type": "step", "step": 1}]
    path.write_text("\n".join(map(json.dumps, lines)) + "\n")
    with pytest.raises(LogError, match=f"^{path}:3: plan record.*{message}"):
        AgentLog.read(path)


def _plan(step, start, xyz=((0.0, 0.0, 1.0),)):
    return {"type": "plan", "step": step, "start": start, "xyz": [list(p) for p in xyz]}


@pytest.mark.parametrize("plans, line, message", [
    ([_plan(-5, 0)], 3, "start 0 and step -5 are not 0 <= start <= step"),
    ([_plan(10**15, 0)], 3, "step 1000000000000000 are not"),
    ([_plan(0, 3)], 3, "start 3 and step 0 are not"),
    ([_plan(0, 0, [(float("nan"), 0.0, 1.0)])], 3, "non-finite coordinate"),
    ([_plan(0, 0, [(0.0, 0.0, float("inf"))])], 3, "non-finite coordinate"),
    ([_plan(1, 1), _plan(1, 1)], 4, "of step 1 after one of step 1: plan steps must increase"),
])
def test_review_plan_records_out_of_order_or_non_finite_are_refused(tmp_path, plans, line,
                                                                     message):
    """Negative, runaway or duplicated plan steps, a start after its step and NaN/inf
    coordinates were read and exported silently (drawn as a plan in force, or never)."""
    path = tmp_path / "uav.jsonl"
    lines = [{"type": "header", "format": LOG_FORMAT, "role": "uav"},
             {"type": "step", "step": 0}, *plans, {"type": "step", "step": 1}]
    path.write_text("\n".join(map(json.dumps, lines)) + "\n")
    with pytest.raises(LogError, match=f"^{re.escape(str(path))}:{line}: plan record.*{message}"):
        AgentLog.read(path)
    usv_plan = _plan(0, 0, [(0.0, 0.0, None)])  # a USV plan has no heights: still valid
    path.write_text("\n".join(map(json.dumps, lines[:2] + [usv_plan] + lines[-1:])) + "\n")
    assert np.isnan(AgentLog.read(path).plans[0][2][0, 2])
