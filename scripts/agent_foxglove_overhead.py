"""Step-time overhead of ``agent --foxglove``, measured side by side in one deployed run.

The UAV agent runs in this process (as ``dmpc-codegen agent uav`` builds it, over Zenoh on
loopback) against a ``dmpc-codegen agent usv`` child process. Its live view serves a loopback
client subscribed to every channel; the runner's observer alternates blocks of steps with
the view on (each row handed to the live view) and off (nothing handed over), so both sides
see the same machine load. Per step, from the UAV log and the observer:

- step time: from the tick (when the loop woke up) to the end of the observer call, i.e. the
  loop's whole work for the step (receive, solve, command, send, log, plan record, hand-over);
- compute: the log's ``uav_ms`` (tick to the command sent, before logging);
- hand-over: the observer call alone;
- next wake-up late: the following step's ``late_ms`` (what the publisher costs the loop).

    .venv/bin/python scripts/agent_foxglove_overhead.py [SCENARIO] [--block 20]
        [--backend python] [--horizon N]
"""

from __future__ import annotations

import argparse
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from dmpc_codegen.deploy.app import AgentSpec, build_runner
from dmpc_codegen.deploy.log import AgentLog
from dmpc_codegen.export.channels import topics
from dmpc_codegen.export.live import AgentFeed, LiveView
from dmpc_codegen.export.probe import Probe


class Toggled:
    """The runner's observer: the live feed in odd blocks of steps, nothing in even ones."""

    def __init__(self, feed: AgentFeed, block: int):
        self.feed, self.block = feed, block
        self.runner = None
        self.samples: dict[int, tuple[bool, float, float]] = {}
        """step: (view on, hand-over s, step time s)."""

    def __call__(self, row: dict, plan) -> None:
        k = int(row["step"])
        on = (k // self.block) % 2 == 1
        start = time.perf_counter()
        if on:
            self.feed(row, plan)
        elif plan is not None:
            self.feed.points = plan[1]  # keep the plan in force for the next "on" block
        hand = time.perf_counter() - start
        runner = self.runner
        tick = runner.session.t0 + k * runner.Ts + (row.get("late_ms") or 0.0) / 1e3
        self.samples[k] = (on, hand, runner.clock() - tick)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def scenario_file(args, folder: Path) -> str:
    if args.horizon is None:
        return args.scenario
    path = folder / "scenario.yaml"
    path.write_text(f"extends: {Path(args.scenario).resolve()}\nhorizon: {args.horizon}\n")
    return str(path)


def run(args, folder: Path) -> tuple[Toggled, list[dict], int]:
    scenario, port = scenario_file(args, folder), free_port()
    usv = subprocess.Popen([sys.executable, "-m", "dmpc_codegen.cli", "agent", "usv",
                            "--config", scenario, "--backend", args.backend,
                            "--peer", f"tcp/127.0.0.1:{port}", "--log", str(folder / "usv.jsonl"),
                            "--start-timeout", "120"], stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
    runner = build_runner(AgentSpec(role="uav", config_path=scenario, backend=args.backend,
                                    listen=[f"tcp/127.0.0.1:{port}"], start_timeout_s=120.0,
                                    log_path=str(folder / "uav.jsonl")))
    view = LiveView(runner.config, port=0, deploy=True)
    probe = Probe(view.port, set(topics(plans=True, deploy=True)))
    observer = Toggled(AgentFeed(view, "uav"), args.block)
    runner.observer, observer.runner = observer, runner
    sys.setswitchinterval(0.0005)  # as `dmpc-codegen agent` runs
    try:
        runner.run()
    finally:
        runner.transport.close()
        view.close()
        probe.close()
        usv.wait(60)
    received = sum(len(v) for v in probe.received.values())
    return observer, AgentLog.read(folder / "uav.jsonl").rows, received


def table(observer: Toggled, rows: list[dict], block: int) -> None:
    late = {int(r["step"]): r.get("late_ms") for r in rows}
    compute = {int(r["step"]): r.get("uav_ms") for r in rows}
    print(f"{'view':<5} {'steps':>5} | {'step time median':>16} {'p95':>7} {'max':>7} | "
          f"{'compute median':>14} {'p95':>7} | {'hand-over median':>16} {'p95':>7} | "
          f"{'next wake-up late median':>24} {'p95':>7}   (ms)")
    for on in (False, True):
        # The first block includes the first solves (warm-up); the final row has no step.
        steps = [k for k, s in observer.samples.items() if s[0] == on and k >= block
                 and compute.get(k) is not None and late.get(k + 1) is not None]
        step_ms = np.array([observer.samples[k][2] for k in steps]) * 1e3
        hand_ms = np.array([observer.samples[k][1] for k in steps]) * 1e3
        comp = np.array([compute[k] for k in steps])
        nxt = np.array([late[k + 1] for k in steps])
        print(f"{'on' if on else 'off':<5} {len(steps):>5} | {np.median(step_ms):>16.3f} "
              f"{np.percentile(step_ms, 95):>7.3f} {step_ms.max():>7.3f} | "
              f"{np.median(comp):>14.3f} {np.percentile(comp, 95):>7.3f} | "
              f"{np.median(hand_ms):>16.3f} {np.percentile(hand_ms, 95):>7.3f} | "
              f"{np.median(nxt):>24.3f} {np.percentile(nxt, 95):>7.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="configs/scenarios/nominal.yaml")
    parser.add_argument("--block", type=int, default=20, help="steps per on/off block")
    parser.add_argument("--backend", default="python", help="QP backend of both agents")
    parser.add_argument("--horizon", type=int, default=None, help="override the horizon N")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="agent-foxglove-") as folder:
        observer, rows, received = run(args, Path(folder))
    overruns = sum(int(r.get("overrun") or 0) for r in rows)
    print(f"{args.scenario} (backend {args.backend}, N = {args.horizon or 'scenario'}): UAV agent "
          f"{len(rows)} rows, {overruns} overruns, blocks of {args.block}; client received "
          f"{received} messages")
    table(observer, rows, args.block)


if __name__ == "__main__":
    main()
