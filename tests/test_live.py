"""The live Foxglove WebSocket view: a client on loopback receives the run's messages."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from dmpc_codegen.config import load_config
from dmpc_codegen.errors import DmpcError
from dmpc_codegen.export.channels import STATIC_REPEAT_STEPS, step_ns, topics
from dmpc_codegen.export.live import LiveView, RealTimeFeed
from dmpc_codegen.export.probe import Probe
from dmpc_codegen.sim.output import read_run

from .helpers.net import connect, free_port, wait_for

ROOT = Path(__file__).resolve().parents[1]
NOMINAL = "configs/scenarios/nominal.yaml"


def row(k: int, ts: float) -> dict:
    return {"t": k * ts, "step": k, "uav_x": 0.1 * k, "uav_y": 0.0, "uav_h": 7.0 - 0.01 * k,
            "uav_vx": 1.0, "uav_vy": 0.0, "uav_w": -0.2, "usv_x": -6.0, "usv_y": 6.0,
            "usv_vx": 1.0, "usv_vy": 0.0, "d": 8.0, "h_min": 4.0, "margin": 3.0 - 0.01 * k,
            "link_down": 0, "uav_ms": 1.0, "usv_ms": 1.0, "a_x": 0.5, "a_y": 0.0,
            "w_cmd": -0.3, "roll": 0.0, "pitch": 0.05, "usv_a_x": 0.1, "usv_a_y": 0.0}


@pytest.fixture
def view():
    config = load_config(NOMINAL)
    live = LiveView(config, port=0, plans=False)
    yield live
    live.close()


WARM_UP_STEP = 10_000
"""Steps of the rows sent until the subscription is live: never one of the test's steps."""


def subscribed(view, probe: Probe, ts: float) -> None:
    """Warm-up rows until one arrives: the server takes the probe's subscription in its own
    time (a loaded machine took longer than the probe's 0.2 s) and drops messages until then."""
    for i in range(1200):
        view.submit(row(WARM_UP_STEP + i, ts))
        # Every row topic: the server takes each channel's subscription separately.
        if wait_for(lambda: all(probe.received[t] for t in ("/tf", "/landing", "/uav/command")),
                    timeout_s=0.05):
            return
    raise AssertionError("the probe's subscription never became live")


def test_live_server_delivers_the_run_to_a_loopback_client(view):
    ts = view.config.sample_time
    wanted = {"/tf", "/landing", "/uav/command", "/scene"}
    assert set(topics(plans=False)) >= wanted
    probe = Probe(view.port, wanted)
    stamps = [step_ns(k, ts) for k in range(25)]

    def of_the_rows(topic):
        return [(t, p) for t, p in probe.received[topic] if t in stamps]

    try:
        subscribed(view, probe, ts)
        scenes = len(probe.received["/scene"])
        rows = [row(k, ts) for k in range(25)]
        for r in rows:
            view.submit(r)
        assert wait_for(lambda: all(len(of_the_rows(t)) == 25
                                    for t in ("/tf", "/landing", "/uav/command")), timeout_s=60)
        # The scene again within STATIC_REPEAT_STEPS rows, for a viewer that joined late.
        assert len(rows) >= STATIC_REPEAT_STEPS and len(probe.received["/scene"]) > scenes
    finally:
        probe.close()
    landing = [json.loads(p)["margin"] for _, p in of_the_rows("/landing")]
    assert landing == [r["margin"] for r in rows]
    assert [t for t, _ in of_the_rows("/tf")] == stamps


def test_real_time_feed_paces_the_loop_to_the_sample_period(view):
    now = [100.0]
    slept = []

    def sleep(s):
        slept.append(s)
        now[0] += s

    feed = RealTimeFeed(view, 0.05, clock=lambda: now[0], sleep=sleep)
    for k in range(4):
        now[0] += 0.01  # the step's work
        assert feed(row(k, 0.05)) is False
    # Paced from the end of step 0; then 10 ms of work leaves 40 ms of sleep each step.
    assert slept == pytest.approx([0.05, 0.04, 0.04, 0.04])
    now[0] += 0.2  # a step that overran is not made up for by sleeping less than nothing
    feed(row(4, 0.05))
    assert len(slept) == 4


def test_a_port_in_use_is_a_one_line_error(view):
    with pytest.raises(DmpcError, match="--foxglove-port: cannot serve on 127.0.0.1:"):
        LiveView(view.config, port=view.port, plans=False)


@pytest.mark.realtime
def test_simulate_foxglove_serves_the_run_live_in_real_time(tmp_path):
    (tmp_path / "s.yaml").write_text(f"extends: {ROOT}/{NOMINAL}\nhorizon: 20\nduration_s: 3.0\n")
    port = free_port()
    cmd = [sys.executable, "-m", "dmpc_codegen.cli", "simulate", str(tmp_path / "s.yaml"),
           "--out", str(tmp_path / "run"), "--no-plots", "--foxglove",
           "--foxglove-port", str(port)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        probe = connect(port, {"/landing", "/plan/uav"})
        out, err = proc.communicate(timeout=60)
        probe.close()
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert f"ws://localhost:{port}" in err
    _, rows, summary = read_run(tmp_path / "run")
    landing = probe.received["/landing"]
    # Joined while the solvers were built (or, on a slow machine, during the run): it sees
    # every row from then on, in order, to the final state.
    assert len(landing) >= 10
    tail = rows[len(rows) - len(landing):]
    ts = load_config(tmp_path / "s.yaml").sample_time
    assert [t for t, _ in landing] == [step_ns(int(r["step"]), ts) for r in tail]
    assert [json.loads(p)["margin"] for _, p in landing] == pytest.approx(
        [r["margin"] for r in tail], rel=1e-8)
    # Paced: never faster than real time (unpaced, this landing runs ~13x real time). A
    # loaded machine can only make it slower, so there is no lower bound.
    assert summary["realtime_factor"] <= 1.0 + 1e-6
    assert probe.received["/plan/uav"]
