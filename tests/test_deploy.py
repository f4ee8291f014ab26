"""The two-process deployment: UAV and USV agents as separate OS processes over Zenoh (loopback).

Small horizon (N = 20) and the interpreted backend; the nominal landing uses compiled solvers,
generated for the test (or taken from $DMPC_TEST_GENERATED). Each landing runs in real time
(~11 s, marked ``realtime``); every process still running at the end of a test is killed.
The bad-option tests start no landing: they run the command in this process (the option is
refused before anything is built).
"""

import json
import os
import signal
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

from dmpc_codegen.deploy.merge import merge_logs
from dmpc_codegen.sim.simulator import simulate

from .helpers.cli import agent_refusing_to_build
from .helpers.net import free_port
from .helpers.scenarios import small_scenario_text, write_small_scenario
from .helpers.safety import true_margins

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "dmpc_codegen.cli"]
def scenario(tmp_path, duration=20.0) -> str:
    return write_small_scenario(tmp_path / "deploy_n20.yaml", duration_s=duration)


class Pair:
    """Both agents as child processes; the UAV listens, the USV connects."""

    def __init__(self, tmp_path, config, backend="python", extra=(), solvers=None):
        port = free_port()
        self.logs = {role: tmp_path / f"{role}.jsonl" for role in ("uav", "usv")}
        self.procs = {}
        for role, endpoint in (("uav", ["--listen", f"tcp/127.0.0.1:{port}"]),
                               ("usv", ["--peer", f"tcp/127.0.0.1:{port}"])):
            cmd = [*CLI, "agent", role, "--config", config, "--backend", backend,
                   "--log", str(self.logs[role]), "--start-timeout", "30", *endpoint, *extra]
            if solvers:
                cmd += ["--solver-dir", solvers]
            self.procs[role] = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE,
                                                stderr=subprocess.STDOUT, text=True)

    def wait(self, timeout=60.0) -> dict:
        outputs = {}
        for role, proc in self.procs.items():
            out, _ = proc.communicate(timeout=timeout)
            outputs[role] = (proc.returncode, out)
        return outputs

    def rows(self, role) -> list[dict]:
        if not self.logs[role].exists():
            return []
        rows = []
        for line in self.logs[role].read_text().splitlines():
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                continue
            if record.get("type") == "step":
                rows.append(record)
        return rows

    def close(self) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.kill()
            proc.communicate()


@pytest.fixture
def pairs():
    started = []

    def start(*args, **kwargs):
        pair = Pair(*args, **kwargs)
        started.append(pair)
        return pair
    yield start
    for pair in started:
        pair.close()


def check_exit(outputs):
    for role, (code, out) in outputs.items():
        assert code == 0, f"{role} exited {code}:\n{out}"


def land(pairs, tmp_path, **kwargs):
    pair = pairs(tmp_path, scenario(tmp_path), **kwargs)
    check_exit(pair.wait())
    config, rows, summary = merge_logs(pair.logs["uav"], pair.logs["usv"])
    return pair, config, rows, summary


@pytest.mark.realtime
def test_nominal_landing_over_zenoh_with_compiled_solvers(pairs, tmp_path, generated):
    """The agents' default backend; the interpreted one flies the other landings."""
    pair, config, rows, summary = land(pairs, tmp_path, backend="compiled", solvers=generated)
    assert summary["backend"] == "compiled" and summary["landed"], summary
    assert summary["safety_violation_steps"] == 0
    assert true_margins(rows, config.safety).min() >= -1e-6
    assert summary["touchdown_distance_m"] < config.safety.d_l
    assert summary["messages_sent"] > 300 and summary["messages_lost"] == 0
    deployment = summary["deployment"]
    assert deployment["uav_stop_reason"] == "landed"
    assert deployment["usv_stop_reason"] == "uav_landed"
    assert deployment["usv_extrapolated_steps"] == 0 and deployment["guard_steps"] == 0
    assert deployment["uav_decoder"].get("accepted", 0) > 150
    assert deployment["uav_message_bytes"]["trajectory"] == 38 + 21 * 4 * 8
    # The same agents as in simulation, so (to within timing jitter) the same landing.
    simulated = simulate(config).summary
    assert summary["landing_time_s"] == pytest.approx(simulated["landing_time_s"], abs=0.25)
    # The merged run directory is the simulator's: summary.json, timeseries.csv, plots.
    out = tmp_path / "run"
    result = subprocess.run([*CLI, "plot", "--merge", str(pair.logs["uav"]), str(pair.logs["usv"]),
                             "--out", str(out)], cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert {"summary.json", "timeseries.csv", "altitude_vs_distance.png"} <= {p.name for p in out.iterdir()}
    assert json.loads((out / "summary.json").read_text())["landed"] is True


@pytest.mark.realtime
def test_distributed_stays_safe_through_a_drop_window(pairs, tmp_path):
    _, config, rows, summary = land(pairs, tmp_path, extra=["--drop-window", "4:2.5"])
    assert summary["safety_violation_steps"] == 0, summary
    assert true_margins(rows, config.safety).min() >= -1e-6
    assert summary["landed"]
    links = summary["deployment"]["links"]
    # 2.5 s at 20 Hz: 50 messages dropped each way, none lost otherwise.
    assert links["uav_to_usv"]["injected"] == 50 and links["usv_to_uav"]["injected"] == 50
    down = [r["t"] for r in rows if r["link_down"]]
    assert down[0] == pytest.approx(4.0) and down[-1] == pytest.approx(6.45)
    # N = 20 (1 s) is shorter than the break: the guard held the UAV up meanwhile.
    assert summary["deployment"]["guard_steps"] > 0


@pytest.mark.realtime
def test_uav_stays_out_of_the_danger_region_when_the_usv_dies(pairs, tmp_path):
    pair = pairs(tmp_path, scenario(tmp_path, duration=9.0))
    deadline = time.monotonic() + 40
    while not any(r["t"] >= 3.0 for r in pair.rows("uav")):  # mid-approach
        assert time.monotonic() < deadline, "the agents did not start"
        assert pair.procs["uav"].poll() is None, pair.procs["uav"].communicate()
        time.sleep(0.05)
    pair.procs["usv"].send_signal(signal.SIGKILL)
    killed_at = pair.rows("usv")[-1]["step"]
    outputs = pair.wait()
    assert outputs["uav"][0] == 0, outputs["uav"][1]
    config, rows, summary = merge_logs(pair.logs["uav"], pair.logs["usv"])
    uav_rows = pair.rows("uav")
    assert summary["deployment"]["usv_stop_reason"].startswith("killed")
    assert summary["deployment"]["uav_stop_reason"] == "duration"
    # The UAV never entered the danger region around the (coasting) boat ...
    assert summary["safety_violation_steps"] == 0, summary
    assert true_margins(rows, config.safety).min() >= -1e-6
    assert not summary["landed"] and summary["deployment"]["usv_extrapolated_steps"] > 50
    # ... and, once the last plan ran out (N = 20 steps), it climbed back to the safe height.
    guarded = [r for r in uav_rows if r.get("guard")]
    assert guarded and guarded[0]["step"] <= killed_at + 20 + 3
    assert uav_rows[-1]["uav_h"] >= config.safety.h_s - 0.05
    assert min(r["uav_h"] for r in uav_rows if r["step"] > guarded[0]["step"] + 40) >= config.safety.h_s - 0.05


@pytest.fixture
def run_agent(monkeypatch):
    """`agent ARGS` in this process, for options refused before anything is built."""
    refusing = agent_refusing_to_build(monkeypatch)
    return lambda tmp_path, *args: refusing(*args)


def test_cli_errors_are_one_line(tmp_path, run_agent):
    bad = run_agent(tmp_path, "uav", "--config", scenario(tmp_path), "--backend", "python",
                    "--peer", "tcp/localhost")
    one_line_error(bad, "--peer")


def one_line_error(result, option):
    """Exit 2 and a single 'Error: <option>: ...' line on stderr."""
    errors = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == 2, result.stderr
    assert len(errors) == 1 and errors[0].startswith(f"Error: {option}"), result.stderr


def test_a_failed_start_is_one_line_and_keeps_the_previous_log(tmp_path):
    log = tmp_path / "usv.jsonl"
    log.write_text('{"type": "header", "format": "previous run"}\n')
    alone = subprocess.run([*CLI, "agent", "usv", "--config", scenario(tmp_path), "--backend",
                            "python", "--listen", f"tcp/127.0.0.1:{free_port()}",
                            "--start-timeout", "0.5", "--log", str(log)],
                           cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert alone.returncode == 2 and "no UAV agent heard" in alone.stderr
    assert "Traceback" not in alone.stderr
    assert log.read_text() == '{"type": "header", "format": "previous run"}\n'


def test_an_unwritable_log_is_a_one_line_error(tmp_path, run_agent):
    unwritable = run_agent(tmp_path, "usv", "--config", scenario(tmp_path), "--backend", "python",
                           "--listen", f"tcp/127.0.0.1:{free_port()}", "--log", str(tmp_path))
    one_line_error(unwritable, "--log")


@pytest.mark.parametrize("value", ["nan", "-1", "0", "inf"])
def test_start_timeout_must_be_positive_and_finite(tmp_path, run_agent, value):
    result = run_agent(tmp_path, "uav", "--config", scenario(tmp_path), "--backend", "python",
                       "--listen", f"tcp/127.0.0.1:{free_port()}", "--start-timeout", value)
    one_line_error(result, "--start-timeout")


@pytest.mark.parametrize("args, flag, reason", [
    (["--vehicle", "bogus"], "--vehicle", "expected sim or mavlink:CONNECTION, got 'bogus'"),
    (["--seed", "-1"], "--seed", "must be in [0, 2**64), got -1"),
    (["--key-file", "short.key"], "--key-file", "short.key holds 5 bytes"),
])
def test_refused_agent_options_are_named_by_their_flags(tmp_path, run_agent, args, flag, reason):
    (tmp_path / "short.key").write_text("short")
    args = [str(tmp_path / a) if a.endswith(".key") else a for a in args]
    result = run_agent(tmp_path, "uav", "--config", scenario(tmp_path), "--backend", "python",
                       "--listen", f"tcp/127.0.0.1:{free_port()}", *args)
    one_line_error(result, f"{flag}: ")
    assert reason in result.stderr


@pytest.mark.parametrize("value", ["", "a//b", "/dmpc", "dmpc/*", "a?b"])
def test_bad_prefix_is_a_one_line_error(tmp_path, run_agent, value):
    result = run_agent(tmp_path, "uav", "--config", scenario(tmp_path), "--backend", "python",
                       "--listen", f"tcp/127.0.0.1:{free_port()}", "--prefix", value)
    one_line_error(result, "--prefix")


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupted_agent_exits_128_plus_the_signal(tmp_path, signum, status):
    proc = subprocess.Popen([*CLI, "agent", "usv", "--config", scenario(tmp_path), "--backend",
                             "python", "--listen", f"tcp/127.0.0.1:{free_port()}",
                             "--log", str(tmp_path / "usv.jsonl")],
                            cwd=ROOT, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONFAULTHANDLER": "1"})
    try:
        assert "waiting for the UAV agent" in proc.stderr.readline()
        proc.send_signal(signum)
        try:
            assert proc.wait(timeout=30) == status
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGABRT)
            raise AssertionError(proc.communicate()[1][-5000:]) from None
    finally:
        proc.kill()
        proc.communicate()


def test_guard_after_is_reported_under_its_own_name(tmp_path, run_agent):
    result = run_agent(tmp_path, "uav", "--config", scenario(tmp_path), "--backend", "python",
                       "--listen", f"tcp/127.0.0.1:{free_port()}", "--guard-after", "1")
    one_line_error(result, "--guard-after")
    assert "stale_guard_s" not in result.stderr


@pytest.mark.realtime
def test_config_mismatch_says_config_differs(tmp_path):
    port = free_port()
    other = tmp_path / "other.yaml"
    other.write_text(small_scenario_text(duration_s=20.0).replace("horizon: 20\n", "horizon: 30\n", 1))
    uav = subprocess.Popen([*CLI, "agent", "uav", "--config", scenario(tmp_path), "--backend",
                            "python", "--listen", f"tcp/127.0.0.1:{port}", "--log",
                            str(tmp_path / "uav.jsonl")], cwd=ROOT, stderr=subprocess.PIPE, text=True)
    usv = subprocess.Popen([*CLI, "agent", "usv", "--config", str(other), "--backend", "python",
                            "--peer", f"tcp/127.0.0.1:{port}", "--log", str(tmp_path / "usv.jsonl")],
                           cwd=ROOT, stderr=subprocess.PIPE, text=True)
    try:
        for role, proc in (("uav", uav), ("usv", usv)):
            _, err = proc.communicate(timeout=60)
            assert proc.returncode == 2, (role, err)
            assert "config differs" in err and "no UAV agent heard" not in err, (role, err)
    finally:
        for proc in (uav, usv):
            proc.kill()
            proc.communicate()


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """Compiled N = 20 solvers of the distributed algorithm ($DMPC_TEST_GENERATED, or built now)."""
    if os.environ.get("DMPC_TEST_GENERATED"):
        return os.environ["DMPC_TEST_GENERATED"]
    from dmpc_codegen.agents import required_solvers
    from dmpc_codegen.codegen import generate_solvers
    from dmpc_codegen.config import load_config

    tmp = tmp_path_factory.mktemp("deploy_generated")
    config = load_config(scenario(tmp))  # in this process: no second CasADi import
    generate_solvers(config, sorted(required_solvers("distributed", config)), tmp / "generated",
                     jobs=2, c_test=False)
    return str(tmp / "generated")


def _forger(port: int):
    """A third Zenoh peer on the UAV's endpoint, publishing as if it were the USV."""
    import zenoh

    from dmpc_codegen.deploy.transport import zenoh_config
    session = zenoh.open(zenoh_config([], [f"tcp/127.0.0.1:{port}"]))
    return session, session.declare_publisher("dmpc/usv")


def _uav_header(pair) -> dict:
    for line in pair.logs["uav"].read_text().splitlines():
        record = json.loads(line)
        if record.get("type") == "header":
            return record
    raise AssertionError("no UAV header")


@pytest.mark.realtime
def test_forged_frames_and_a_restarted_usv_cost_no_real_message(pairs, tmp_path):
    """Mid-landing: a frame of the right session with sequence number 0xFFFFFFF0, a frame of
    another session, and a second USV agent (a restarted one). The landing goes on with no
    real message lost; the second USV stops with a one-line error and keeps its old log."""
    from dmpc_codegen.agents.messages import TrajectoryMessage
    from dmpc_codegen.deploy.codec import Encoder

    # The USV starts 40 m away (landing at ~20 s): time for the second USV process to start
    # on a loaded machine while the first landing is still on.
    config = tmp_path / "far.yaml"
    write_small_scenario(config, duration_s=40.0, extra="initial:\n  usv: {position: "
                                                         "[-40.0, 6.0], velocity: [0.0, 0.0]}\n")
    pair = pairs(tmp_path, str(config))
    port = int(pair.procs["uav"].args[pair.procs["uav"].args.index("--listen") + 1].rsplit(":", 1)[1])
    deadline = time.monotonic() + 40
    while not pair.rows("uav"):
        assert time.monotonic() < deadline and pair.procs["uav"].poll() is None, "no start"
        time.sleep(0.05)
    session_id = int(_uav_header(pair)["session_id"], 16)
    old_log = tmp_path / "restarted_usv.jsonl"
    old_log.write_text("previous\n")
    restarted = subprocess.Popen([*CLI, "agent", "usv", "--config", str(config),
                                  "--backend", "python", "--peer", f"tcp/127.0.0.1:{port}",
                                  "--log", str(old_log)], cwd=ROOT, stderr=subprocess.PIPE, text=True)
    session, publisher = _forger(port)
    try:
        deadline = time.monotonic() + 30  # the UAV's subscription has reached the forger
        while not publisher.matching_status.matching:
            assert time.monotonic() < deadline, "the forger never saw the UAV's subscriber"
            time.sleep(0.05)
        step = pair.rows("uav")[-1]["step"] + 1
        plan = TrajectoryMessage("usv", step, np.zeros((21, 4)))
        forged = bytearray(Encoder("usv", session=session_id).encode(plan)[:-4])
        struct.pack_into("<I", forged, 10, 0xFFFFFFF0)
        publisher.put(bytes(forged) + struct.pack("<I", zlib.crc32(forged)))
        publisher.put(Encoder("usv", session=session_id ^ 1).encode(plan))
        _, err = restarted.communicate(timeout=60)
    finally:
        session.close()
        restarted.kill()
    assert restarted.returncode == 2 and "already in another session" in err, err
    assert old_log.read_text() == "previous\n"
    check_exit(pair.wait())
    config, rows, summary = merge_logs(pair.logs["uav"], pair.logs["usv"])
    assert summary["landed"] and summary["safety_violation_steps"] == 0, summary
    assert summary["deployment"]["guard_steps"] == 0
    assert summary["deployment"]["links"]["usv_to_uav"]["lost"] == 0
    footer = json.loads(pair.logs["uav"].read_text().splitlines()[-1])
    assert footer["decoder"]["beyond_window"] == 1
    assert footer["decoder"]["session"] >= 2  # the other session's frame + the new USV's HELLOs
    assert footer["peer_restarts"] == 1
    events = [json.loads(line) for line in pair.logs["uav"].read_text().splitlines()
              if '"event"' in line]
    assert [e["event"] for e in events] == ["peer_restarted"]


@pytest.mark.realtime
def test_bench_zenoh_loopback_prints_one_row_per_horizon():
    from dmpc_codegen.deploy.codec import Kind, message_size

    result = subprocess.run([*CLI, "bench", "zenoh", "loopback", "--port", str(free_port()),
                             "--horizons", "5,20", "--count", "5", "--period", "0.01"],
                            cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    rows = [line.split("|")[1:-1] for line in result.stdout.splitlines()[2:]]
    assert [(int(r[0]), int(r[1]), int(r[2])) for r in rows] == \
        [(n, message_size(Kind.TRAJECTORY, n, 4), 5) for n in (5, 20)]
    assert all(0 < float(r[3]) <= float(r[5]) for r in rows)
