"""The fixed-step closed loop: agents ──► links ──► plants, with the safety check each step.

Safe to call from worker threads: no signal handlers, no global state. A caller that wants
to stop a run early (Ctrl-C in the CLI, a campaign's deadline) passes ``stop``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from collections.abc import Callable

import numpy as np
from threadpoolctl import threadpool_limits

from ..agents import make_agents
from ..agents.guard import StaleGuard
from ..agents.messages import message_step
from ..backends import solver_factory
from ..config import Config
from ..plans import PlanRecorder, PlanSeries
from ..plants import UAVPlant, USVPlant
from ..plants.base import hold_acceleration
from ..record.columns import (estimation_error_fields, safety_fields, time_fields,
                              uav_command_fields, uav_state_fields, usv_command_fields,
                              usv_state_fields, world_fields)
from ..record.summary import RunSummary, summarize
from .channel import SimulatedChannel


def single_threaded_blas():
    """A context limiting BLAS (and OpenMP) to one thread, for processes that simulate.

    Outside OSQP's own C code the loop's linear algebra is on matrices of at most 9×9 (ZOH
    discretization, Kalman gains): waking OpenBLAS's thread pool costs more than the work — a
    6×6 matrix exponential took ~8 ms with it on the shared 2-core machine and 0.1 ms
    without, with the same result. The limit is process-wide state, so :func:`simulate`
    leaves it to its callers (the CLI, the benchmarks, campaign workers)."""
    return threadpool_limits(1)


@dataclass
class RunResult:
    config: Config
    algorithm: str
    backend: str
    rows: list[dict]
    summary: RunSummary
    counters: dict = field(default_factory=dict)
    plans: dict[str, PlanSeries] | None = None
    """Each agent's plans, as emitted (plans.npz)."""


def state_row(step: int, config: Config, uav: UAVPlant, usv: USVPlant, link_down: bool) -> dict:
    """The row of step ``step`` before any command: true states, safety margin, link."""
    s, b = uav.state, usv.state
    row = {**time_fields(step, config.sample_time), **uav_state_fields(s.x_h, s.x_v),
           **usv_state_fields(b.x_b), **world_fields(s, b)}
    row.update(safety_fields(row, config.safety))
    row["link_down"] = int(link_down)
    return row


class ClosedLoop:
    """Both agents, the stale-plan guard, both plants and both links of one run."""

    def __init__(self, config: Config, algorithm: str, solvers, plans: PlanRecorder | None = None):
        self.config = config
        self.plans = plans or PlanRecorder()
        self.uav_agent, self.usv_agent = make_agents(config, solvers, algorithm)
        self.guard = (StaleGuard(config, solvers, algorithm)
                      if config.safety.stale_guard_s is not None else None)
        self.last_contact = 0
        self.uav, self.usv = UAVPlant(config), USVPlant(config)
        rng = np.random.default_rng(config.seed)
        self.up, self.down = (SimulatedChannel(config.comms, config.sample_time, r) for r in rng.spawn(2))
        self.no_plan_holds = {"uav": 0, "usv": 0}
        """Agents whose solve failed with no plan left: as deployed, the vehicle holds and the
        run ends (``simulate`` stops after that step)."""

    def row(self, k: int) -> dict:
        return state_row(k, self.config, self.uav, self.usv, self.up.in_dropout(k))

    def step(self, k: int) -> dict:
        """One iteration: measure, run both agents, exchange messages, advance the plants."""
        row = self.row(k)
        measured, usv_measured = self.uav.measure(), self.usv.measure()
        row.update(estimation_error_fields(self.uav.state, measured, self.usv.state,
                                           usv_measured))
        start = time.perf_counter()
        inbox = self.down.receive(k)
        self.last_contact = max([self.last_contact] + [message_step(m) for m in inbox])
        out_uav = self.uav_agent.step(k, measured, inbox)
        if self.guard is not None:
            out_uav, guarded = self.guard(k, measured, out_uav, self.last_contact)
            row["guard"] = int(guarded)
        row["uav_ms"] = (time.perf_counter() - start) * 1e3
        start = time.perf_counter()
        out_usv = self.usv_agent.step(k, usv_measured, self.up.receive(k))
        row["usv_ms"] = (time.perf_counter() - start) * 1e3
        uav_command, usv_command = self._applied(out_uav), self._applied(out_usv, usv=True)
        self.uav_agent.applied(uav_command)
        self.usv_agent.applied(usv_command)
        row.update(uav_command_fields(uav_command, out_uav.attitude))
        row.update(usv_command_fields(usv_command))
        self.plans.record("uav", k, out_uav.outbox, out_uav.info)
        self.plans.record("usv", k, out_usv.outbox, out_usv.info)
        for message in out_uav.outbox:
            self.up.send(message, k)
        for message in out_usv.outbox:
            self.down.send(message, k)
        self.uav.step(uav_command)
        self.usv.step(usv_command)
        return row

    def _applied(self, out, usv: bool = False) -> np.ndarray:
        """The agent's command, or the vehicle's hold when its agent has no plan left (a failed
        solve is never applied): a = −k v, the UAV's w_cmd 0 — what a deployed simulated
        vehicle does when told to hold."""
        if not out.no_plan:
            return out.command
        role, plant = ("usv", self.usv) if usv else ("uav", self.uav)
        self.no_plan_holds[role] += 1
        velocity = plant.state.x_b[2:4] if usv else plant.state.x_h[2:4]
        limit = (self.config.usv if usv else self.config.uav).max_acceleration
        hold = np.zeros(len(out.command))
        hold[:2] = hold_acceleration(velocity, limit)
        return hold

    @property
    def held(self) -> bool:
        return any(self.no_plan_holds.values())

    def close(self, last_step: int) -> dict:
        """Release the agents; the run's counters."""
        try:
            self.uav_agent.close()
        finally:
            self.usv_agent.close()
        self.up.close(last_step)
        self.down.close(last_step)
        guard_steps = self.guard.active_steps if self.guard else 0
        return {"uav": self.uav_agent.counters() | {"guard_steps": guard_steps,
                                                    "no_plan_holds": self.no_plan_holds["uav"]},
                "usv": self.usv_agent.counters() | {"no_plan_holds": self.no_plan_holds["usv"]},
                "uav_to_usv": vars(self.up.counters), "usv_to_uav": vars(self.down.counters)}


def simulate(config: Config, algorithm: str | None = None, backend: str = "python",
             solver_dir=None, progress: Callable[[int, int], None] | None = None,
             solvers=None, stop: Callable[[dict], bool] | None = None,
             plans: PlanRecorder | None = None) -> RunResult:
    """Run one landing; stops at touchdown (height ≤ landing tolerance) or after duration_s.

    ``solvers`` replaces the backend's solver factory (e.g. a benchmark baseline), and
    ``stop(row)``, called after each step with its time-series row (``uav_ms``, ``usv_ms``…),
    ends the run early when it returns True. ``plans`` records the agents' plans (a caller
    passes its own to read them during the run).
    """
    algorithm = algorithm or config.algorithm
    loop = ClosedLoop(config, algorithm, solvers or solver_factory(backend, config, solver_dir),
                      plans)
    steps = int(round(config.duration_s / config.sample_time))
    rows: list[dict] = []
    wall = time.perf_counter()
    try:
        for k in range(steps):
            rows.append(loop.step(k))
            if progress:
                progress(k + 1, steps)
            if (loop.uav.state.x_v[0] <= config.landing_tolerance_m or loop.held
                    or (stop and stop(rows[-1]))):
                break
        final = loop.row(len(rows))
    finally:
        counters = loop.close(last_step=len(rows) - 1)
    rows.append(final)
    wall = time.perf_counter() - wall
    summary = summarize(config, algorithm, backend, rows, counters, wall)
    return RunResult(config, algorithm, backend, rows, summary, counters, loop.plans.recorded())
