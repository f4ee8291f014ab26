"""The fixed-step closed loop: agents ──► links ──► plant, with the safety check each step."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..agents import UAVMeasurement, make_agents
from ..agents.guard import StaleGuard
from ..agents.messages import message_step
from ..backends import solver_factory
from ..config import Config
from ..safety import min_height
from .channel import Link
from .plant import Plant, PlantState
from .summary import summarize


@dataclass
class RunResult:
    config: Config
    algorithm: str
    backend: str
    rows: list[dict]
    summary: dict
    counters: dict = field(default_factory=dict)


def _row(step: int, config: Config, s: PlantState, link_down: bool) -> dict:
    d = s.distance
    h_min = float(min_height(d, config.safety))
    return {"t": step * config.sample_time, "step": step,
            "uav_x": s.x_h[0], "uav_y": s.x_h[1], "uav_h": s.x_v[0],
            "uav_vx": s.x_h[2], "uav_vy": s.x_h[3], "uav_w": s.x_v[1],
            "usv_x": s.x_b[0], "usv_y": s.x_b[1], "usv_vx": s.x_b[2], "usv_vy": s.x_b[3],
            "d": d, "h_min": h_min, "margin": s.x_v[0] - h_min, "link_down": int(link_down)}


def simulate(config: Config, algorithm: str | None = None, backend: str = "python",
             solver_dir=None, progress: Callable[[int, int], None] | None = None,
             solvers=None, stop: Callable[[dict], bool] | None = None) -> RunResult:
    """Run one landing; stops at touchdown (height ≤ landing tolerance) or after duration_s.

    ``solvers`` replaces the backend's solver factory (e.g. a benchmark baseline), and
    ``stop(row)``, called after each step with its time-series row (``uav_ms``, ``usv_ms``…),
    ends the run early when it returns True.
    """
    algorithm = algorithm or config.algorithm
    solvers = solvers or solver_factory(backend, config, solver_dir)
    uav, usv = make_agents(config, solvers, algorithm)
    guard = (StaleGuard(config, solvers, algorithm)
             if config.safety.stale_guard_s is not None else None)
    last_contact = 0
    plant = Plant(config)
    rng = np.random.default_rng(config.seed)
    up, down = (Link(config.comms, config.sample_time, r) for r in rng.spawn(2))
    steps = int(round(config.duration_s / config.sample_time))
    rows: list[dict] = []
    wall = time.perf_counter()
    try:
        for k in range(steps):
            s = plant.state
            row = _row(k, config, s, up.in_dropout(k))
            start = time.perf_counter()
            inbox = down.receive(k)
            last_contact = max([last_contact] + [message_step(m) for m in inbox])
            measured = UAVMeasurement(s.x_h.copy(), s.x_v.copy())
            out_uav = uav.step(k, measured, inbox)
            if guard is not None:
                out_uav, guarded = guard(k, measured, out_uav, last_contact)
                row["guard"] = int(guarded)
            row["uav_ms"] = (time.perf_counter() - start) * 1e3
            start = time.perf_counter()
            out_usv = usv.step(k, s.x_b.copy(), up.receive(k))
            row["usv_ms"] = (time.perf_counter() - start) * 1e3
            row.update(zip(("a_x", "a_y", "w_cmd"), out_uav.command))
            row.update(zip(("roll", "pitch"), out_uav.attitude))
            row.update(zip(("usv_a_x", "usv_a_y"), out_usv.command))
            rows.append(row)
            for message in out_uav.outbox:
                up.send(message, k)
            for message in out_usv.outbox:
                down.send(message, k)
            s = plant.step(out_uav.command, out_usv.command)
            if progress:
                progress(k + 1, steps)
            if s.x_v[0] <= config.landing_tolerance_m or (stop and stop(row)):
                break
        rows.append(_row(len(rows), config, plant.state, up.in_dropout(len(rows))))
    finally:
        uav.close()
        usv.close()
    wall = time.perf_counter() - wall
    counters = {"uav": uav.counters() | {"guard_steps": guard.active_steps if guard else 0},
                "usv": usv.counters(),
                "uav_to_usv": vars(up.counters), "usv_to_uav": vars(down.counters)}
    summary = summarize(config, algorithm, backend, rows, counters, wall)
    return RunResult(config, algorithm, backend, rows, summary, counters)
