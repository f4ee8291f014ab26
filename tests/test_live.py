"""The live Foxglove WebSocket view: a client on loopback receives the run's messages."""

import json

import pytest

from dmpc_codegen.config import load_config
from dmpc_codegen.errors import DmpcError
from dmpc_codegen.export.channels import step_ns, topics
from dmpc_codegen.export.live import LiveView, RealTimeFeed
from dmpc_codegen.export.probe import Probe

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


def test_live_server_delivers_the_run_to_a_loopback_client(view):
    ts = view.channels.config.sample_time
    wanted = {"/tf", "/landing", "/uav/command", "/scene"}
    assert set(topics(plans=False)) >= wanted
    probe = Probe(view.port, wanted)
    try:
        rows = [row(k, ts) for k in range(25)]
        for r in rows:
            view.submit(r)
        assert probe.wait_for({"/tf": 25, "/landing": 25, "/uav/command": 25, "/scene": 1})
    finally:
        probe.close()
    landing = [json.loads(p) for _, p in probe.received["/landing"]]
    assert [m["margin"] for m in landing] == [r["margin"] for r in rows]
    assert [t for t, _ in probe.received["/tf"]] == [step_ns(k, ts) for k in range(25)]
    assert len(probe.received["/scene"]) == 2  # repeated for viewers that join late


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
    # Step k is due at start + k·T_s: 10 ms of work leaves 40 ms of sleep each step.
    assert slept == pytest.approx([0.04, 0.04, 0.04, 0.04])
    now[0] += 0.2  # a step that overran is not made up for by sleeping less than nothing
    feed(row(4, 0.05))
    assert len(slept) == 4


def test_a_port_in_use_is_a_one_line_error(view):
    with pytest.raises(DmpcError, match="--foxglove-port: cannot serve on 127.0.0.1:"):
        LiveView(view.channels.config, port=view.port, plans=False)
