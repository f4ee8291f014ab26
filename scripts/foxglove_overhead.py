"""Step-time overhead of ``--foxglove``, measured side by side in one real-time run.

One paced simulation (as ``simulate --foxglove`` runs it) with a live view and a loopback
client subscribed to every channel; the feed alternates blocks of steps with the view on and
off, so both sides see the same machine load. Per step it measures the control loop's work
(agents, links, plants: from waking up to the next hook call), the hand-over (queueing the
row; it includes the publisher thread taking the GIL to publish it, time the loop would
otherwise sleep) and the wake-up lateness (when the loop resumes after the hook, against
the next step's due time: what the publisher costs the control loop).

    .venv/bin/python scripts/foxglove_overhead.py [SCENARIO] [--block 20]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from dmpc_codegen.config import load_config
from dmpc_codegen.export.channels import topics
from dmpc_codegen.export.live import LiveView, RealTimeFeed
from dmpc_codegen.plans import PlanRecorder
from dmpc_codegen.export.probe import Probe
from dmpc_codegen.sim.simulator import simulate


class Off:
    def submit(self, *args) -> None:
        pass


class TimedView:
    """Forwards to the live view and times each hand-over."""

    def __init__(self, view):
        self.view, self.seconds = view, 0.0

    def submit(self, *args) -> None:
        start = time.perf_counter()
        self.view.submit(*args)
        self.seconds = time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="configs/scenarios/nominal.yaml")
    parser.add_argument("--block", type=int, default=20, help="steps per on/off block")
    args = parser.parse_args()
    config = load_config(args.scenario)
    view = LiveView(config, port=0)
    probe = Probe(view.port, set(topics(plans=True)))
    recorder = PlanRecorder()
    timed, off = TimedView(view), Off()
    feed = RealTimeFeed(view, config.sample_time, plans=recorder.series)
    samples = {"on": [], "off": []}
    last = {"exit_prev": time.perf_counter()}

    def hook(row: dict) -> bool:
        enter = time.perf_counter()
        mode = "on" if (int(row["step"]) // args.block) % 2 else "off"
        feed.view, timed.seconds = (timed if mode == "on" else off), 0.0
        before = time.perf_counter()
        feed(row)
        exit_ = time.perf_counter()
        due = feed.start + (int(row["step"]) + 1) * config.sample_time
        if int(row["step"]) >= args.block:  # the first block includes building the solvers
            samples[mode].append((enter - last["exit_prev"], before - enter + timed.seconds,
                                  max(time.monotonic() - due, 0.0)))
        last["exit_prev"] = exit_
        return False

    try:
        result = simulate(config, stop=hook, plans=recorder)
    finally:
        view.close()
        probe.close()
    received = sum(len(v) for v in probe.received.values())
    print(f"{args.scenario}: {result.summary['steps']} steps at T_s = {config.sample_time} s, "
          f"real-time paced, blocks of {args.block}; client received {received} messages")
    print(f"{'view':<5} {'steps':>5} | {'loop work median':>16} {'p95':>7} {'mean':>7} | "
          f"{'hand-over median':>16} {'p95':>7} | {'wake-up late median':>19} {'p95':>7} "
          f"{'max':>7}   (ms)")
    for mode in ("off", "on"):
        work, hand, late = (np.array(x) * 1e3 for x in zip(*samples[mode]))
        print(f"{mode:<5} {len(work):>5} | {np.median(work):>16.3f} {np.percentile(work, 95):>7.3f} "
              f"{work.mean():>7.3f} | {np.median(hand):>16.3f} {np.percentile(hand, 95):>7.3f} | "
              f"{np.median(late):>19.3f} {np.percentile(late, 95):>7.3f} {late.max():>7.3f}")


if __name__ == "__main__":
    main()
