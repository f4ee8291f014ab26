"""Round-trip latency of agent messages over the deployment transport (Zenoh + codec).

One process echoes, the other sends trajectory messages of horizon N at 20 Hz and times the
echo; half the round trip is the one-way latency without needing synchronized clocks.

    python scripts/zenoh_latency.py echo --listen tcp/0.0.0.0:7450
    python scripts/zenoh_latency.py ping --peer tcp/HOST:7450 --horizon 100 --count 400
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from dmpc_codegen.agents.messages import TrajectoryMessage
from dmpc_codegen.deploy.admission import Decoder, Expectation
from dmpc_codegen.deploy.codec import Encoder, Kind
from dmpc_codegen.deploy.transport import ZenohTransport


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("mode", choices=["ping", "echo"])
    parser.add_argument("--listen", action="append", default=[])
    parser.add_argument("--peer", action="append", default=[])
    parser.add_argument("--horizon", type=int, default=100)
    parser.add_argument("--count", type=int, default=400)
    parser.add_argument("--period", type=float, default=0.05)
    args = parser.parse_args()
    role = "uav" if args.mode == "ping" else "usv"
    transport = ZenohTransport(role, args.listen, args.peer)
    # The echo returns the bytes as they came: the pinger decodes its own messages.
    decoder = Decoder(Expectation(role, {Kind.TRAJECTORY: (args.horizon, 4)},
                                  {Kind.TRAJECTORY: 10**9}, 10**9))
    encoder = Encoder(role)
    try:
        if args.mode == "echo":
            while True:
                for _, data in transport.receive():
                    transport.send_control(data)
                time.sleep(0.0002)
        trajectory = np.random.default_rng(0).normal(size=(args.horizon + 1, 4))
        rtt, size = [], 0
        deadline = time.monotonic() + 30
        while len(rtt) < args.count and time.monotonic() < deadline:
            data = encoder.encode(TrajectoryMessage(role, len(rtt), trajectory))
            size = len(data)
            start = time.perf_counter()
            transport.send_control(data)
            while time.perf_counter() - start < 1.0:
                replies = [d for _, d in transport.receive() if decoder.accept(d) is not None]
                if replies:
                    rtt.append(time.perf_counter() - start)
                    break
                time.sleep(0.0001)
            time.sleep(max(args.period - (time.perf_counter() - start), 0))
        if not rtt:
            raise SystemExit("no echo received (is the echo process running?)")
        one_way = np.array(rtt) / 2 * 1e3
        print(f"{size} B messages, {one_way.size} round trips: one-way latency (RTT/2) median "
              f"{np.median(one_way):.3f} ms, p99 {np.percentile(one_way, 99):.3f} ms, "
              f"max {one_way.max():.3f} ms")
    finally:
        transport.close()


if __name__ == "__main__":
    main()
