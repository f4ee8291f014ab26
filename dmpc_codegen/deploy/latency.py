"""Round-trip latency of agent frames over the deployment transport (Zenoh + codec).

One side echoes, the other sends trajectory frames of horizon N at a fixed period and times
each echo; half the round trip is the one-way latency, without synchronized clocks.
``loopback`` runs both sides in this process (two Zenoh sessions on 127.0.0.1).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np

from ..agents.messages import TrajectoryMessage
from ..errors import DmpcError
from ..record.stats import sample_stats
from .admission import Decoder, Expectation
from .codec import Encoder, Kind
from .transport import ZenohTransport


def echo(transport: ZenohTransport, stop: Callable[[], bool] = lambda: False) -> None:
    """Send every frame back as it came until ``stop()``."""
    while not stop():
        for _, data in transport.receive():
            transport.send_control(data)
        time.sleep(0.0002)


def ping(transport: ZenohTransport, horizon: int, count: int, period_s: float,
         timeout_s: float = 30.0) -> dict:
    """Time ``count`` echoes of (N + 1) × 4 trajectory frames; one row of the table."""
    role = transport.role
    # The echo returns our own frames: the pinger decodes them as from itself.
    decoder = Decoder(Expectation(role, {Kind.TRAJECTORY: (horizon, 4)}, {Kind.TRAJECTORY: 10**9},
                                  10**9))
    encoder = Encoder(role)
    trajectory = np.random.default_rng(0).normal(size=(horizon + 1, 4))
    rtt, size = [], 0
    deadline = time.monotonic() + timeout_s
    while len(rtt) < count and time.monotonic() < deadline:
        data = encoder.encode(TrajectoryMessage(role, len(rtt), trajectory))
        size = len(data)
        start = time.perf_counter()
        transport.send_control(data)
        while time.perf_counter() - start < 1.0:
            if any(decoder.accept(d) is not None for _, d in transport.receive()):
                rtt.append(time.perf_counter() - start)
                break
            time.sleep(0.0001)
        time.sleep(max(period_s - (time.perf_counter() - start), 0))
    if not rtt:
        raise DmpcError("no echo received within "
                        f"{timeout_s:g} s (is `dmpc-codegen bench zenoh echo` running?)")
    one_way = sample_stats(np.array(rtt) / 2 * 1e3, ("count", "median", "p99", "max"))
    return {"horizon": horizon, "bytes": size, "round_trips": one_way.pop("count")} | \
        {f"{name}_ms": value for name, value in one_way.items()}


def loopback(port: int, horizons: list[int], count: int, period_s: float) -> list[dict]:
    """Both sides in this process: an echo thread and the pinger, one row per horizon."""
    echoer = ZenohTransport("usv", [f"tcp/127.0.0.1:{port}"], [])
    pinger = ZenohTransport("uav", [], [f"tcp/127.0.0.1:{port}"])
    done = threading.Event()
    thread = threading.Thread(target=echo, args=(echoer, done.is_set), daemon=True)
    thread.start()
    try:
        return [ping(pinger, n, count, period_s) for n in horizons]
    finally:
        done.set()
        thread.join(timeout=2)
        pinger.close()
        echoer.close()


def format_markdown(rows: list[dict]) -> str:
    lines = ["| N | frame (bytes) | round trips | one-way median (ms) | p99 (ms) | max (ms) |",
             "|---|---|---|---|---|---|"]
    lines += [f"| {r['horizon']} | {r['bytes']} | {r['round_trips']} | {r['median_ms']:.3f} | "
              f"{r['p99_ms']:.3f} | {r['max_ms']:.3f} |" for r in rows]
    return "\n".join(lines)
