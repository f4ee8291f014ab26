"""The fixed-step closed loop: two agent turns (:mod:`dmpc_codegen.turn`) over simulated
vehicles ──► channels, with the safety check each step.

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
from ..backends import solver_factory
from ..config import Config
from ..plans import PlanRecorder, PlanSeries
from ..plants import simulated_vehicle
from ..record.columns import (estimation_error_fields, safety_fields, time_fields,
                              uav_state_fields, usv_state_fields, world_fields)
from ..record.summary import RunSummary, summarize
from ..roles import ROLES, Role
from ..turn import AgentTurn, Reading, StopReason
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


def state_row(step: int, config: Config, uav, usv, link_down: bool) -> dict:
    """The row of step ``step`` before any command: true states (``uav``, ``usv``: the plants'
    states), safety margin, link."""
    row = {**time_fields(step, config.sample_time), **uav_state_fields(uav.x_h, uav.x_v),
           **usv_state_fields(usv.x_b), **world_fields(uav, usv)}
    row.update(safety_fields(row, config.safety))
    row["link_down"] = int(link_down)
    return row


class ClosedLoop:
    """Both agent turns over their simulated vehicles, and both channels of one run.

    Each step: read both vehicles (the turns' stop rule), then each agent acts on what its
    link delivered; what it sends goes on its link for the peer's next steps."""

    def __init__(self, config: Config, algorithm: str, solvers, plans: PlanRecorder | None = None):
        self.config = config
        self.plans = plans or PlanRecorder()
        agents = make_agents(config, solvers, algorithm)
        guard = (StaleGuard(config, solvers, algorithm)
                 if config.safety.stale_guard_s is not None else None)
        self.vehicles = {role: simulated_vehicle(role, config) for role in ROLES}
        self.turns = {role: AgentTurn(role, config, agent, self.vehicles[role],
                                      guard if role.lands else None, self.plans)
                      for role, agent in zip(ROLES, agents)}
        rng = np.random.default_rng(config.seed)
        self.up, self.down = (SimulatedChannel(config.comms, config.sample_time, r)
                          for r in rng.spawn(2))
        self.channels = {Role.UAV: (self.down, self.up), Role.USV: (self.up, self.down)}
        """role ──► (the channel it receives on, the channel it sends on)."""
        self.guard = guard
        self.turn_cpu_ms: dict[Role, float] = {}
        """Each role's last turn in CPU ms of this thread (what the turn cost without the
        scheduler's turns for other processes; a benchmark reads it after each step)."""

    def read(self, k: int) -> dict[Role, Reading]:
        """Both vehicles at the start of step ``k`` (the plants advance to it)."""
        return {role: turn.read(k) for role, turn in self.turns.items()}

    @staticmethod
    def stop_reason(readings: dict[Role, Reading]) -> StopReason | None:
        return next((r.stop for r in readings.values() if r.stop is not None), None)

    def row(self, k: int) -> dict:
        uav, usv = (self.vehicles[role].true_state() for role in ROLES)
        return state_row(k, self.config, uav, usv, self.up.in_dropout(k))

    def step(self, k: int, readings: dict[Role, Reading]) -> dict:
        """One iteration after ``read(k)``: both agents act, their messages go on the channels."""
        row = self.row(k)
        uav, usv = (self.vehicles[role].true_state() for role in ROLES)
        row.update(estimation_error_fields(uav, readings[Role.UAV].measured, usv,
                                           readings[Role.USV].measured))
        outputs = {}
        for role, turn in self.turns.items():
            start, cpu = time.perf_counter(), time.thread_time()
            receive, _ = self.channels[role]
            outputs[role] = turn.act(readings[role], receive.receive(k))
            row[f"{role}_ms"] = (time.perf_counter() - start) * 1e3
            self.turn_cpu_ms[role] = (time.thread_time() - cpu) * 1e3
        for role in ROLES:
            row.update(outputs[role].fields)
            _, send = self.channels[role]
            for message in outputs[role].outbox:
                send.send(message, k)
        return row

    def close(self, last_step: int) -> dict:
        """Release the agents; the run's counters."""
        try:
            self.turns[Role.UAV].close()
        finally:
            self.turns[Role.USV].close()
        self.up.close(last_step)
        self.down.close(last_step)
        guard_steps = self.guard.active_steps if self.guard else 0
        uav, usv = self.turns[Role.UAV], self.turns[Role.USV]
        return {"uav": uav.agent.counters() | {"guard_steps": guard_steps,
                                               "no_plan_holds": uav.holds},
                "usv": usv.agent.counters() | {"no_plan_holds": usv.holds},
                "uav_to_usv": vars(self.up.counters), "usv_to_uav": vars(self.down.counters)}


def simulate(config: Config, algorithm: str | None = None, backend: str = "python",
             solver_dir=None, progress: Callable[[int, int], None] | None = None,
             solvers=None, stop: Callable[[dict], bool] | None = None,
             plans: PlanRecorder | None = None,
             on_loop: Callable[[ClosedLoop], None] | None = None) -> RunResult:
    """Run one landing; stops at touchdown or after duration_s (the turns' stop rule,
    :mod:`dmpc_codegen.turn`: the UAV's reported height, or a hold with no plan left).

    ``solvers`` replaces the backend's solver factory (e.g. a benchmark baseline), and
    ``stop(row)``, called after each step with its time-series row (``uav_ms``, ``usv_ms``…),
    ends the run early when it returns True. ``plans`` records the agents' plans (a caller
    passes its own to read them during the run). ``on_loop`` gets the ClosedLoop before
    step 0 (a benchmark reads its ``turn_cpu_ms`` from ``stop``).
    """
    algorithm = algorithm or config.algorithm
    loop = ClosedLoop(config, algorithm, solvers or solver_factory(backend, config, solver_dir),
                      plans)
    if on_loop:
        on_loop(loop)
    steps = int(round(config.duration_s / config.sample_time))
    rows: list[dict] = []
    wall = time.perf_counter()
    try:
        k, readings = 0, loop.read(0)
        while True:
            rows.append(loop.step(k, readings))
            if progress:
                progress(k + 1, steps)
            k += 1
            readings = loop.read(k)
            # As before the turns: ``stop`` sees every row but the touchdown's (or hold's).
            if loop.stop_reason(readings) or (stop and stop(rows[-1])) or k >= steps:
                break
        final = loop.row(k)
    finally:
        counters = loop.close(last_step=len(rows) - 1)
    rows.append(final)
    wall = time.perf_counter() - wall
    summary = summarize(config, algorithm, backend, rows, counters, wall)
    return RunResult(config, algorithm, backend, rows, summary, counters, loop.plans.recorded())
