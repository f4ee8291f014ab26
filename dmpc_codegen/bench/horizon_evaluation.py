"""One evaluation of ``bench horizon``: a timed closed-loop landing at one horizon.

An evaluation runs the nominal landing (the algorithm's agents, the plant and the links of
:func:`dmpc_codegen.sim.simulator.simulate`) at one horizon and times every iteration: the
UAV side (``agent.step``: all QP updates and solves, d̄/b̄, commands) and the USV side
separately. After ``warmup`` iterations it takes ``iterations`` consecutive ones; the horizon
meets the criterion when their mean and median are both below T_s = 1/rate. For the cascade
the ``inner`` target's criterion is the UAV's per-step (inner) iteration time, which includes
waiting for an outer result that is late; the ``outer`` target's is the outer compute time
(problems (3) + (2) on the UAV, from ``counters()['outer_compute_s']``) within c·T_s over
``iterations`` consecutive outer solves, and the per-step time as well (the whole loop must
keep its rate).

Landings end at touchdown. From the nominal 7 m the run lasts ~200 steps, which holds the
warm-up plus 100 iterations; when more are needed (the cascade's outer criterion needs
100 outer solves = 500+ steps) the UAV starts higher, at |w_min|·(steps needed)·T_s, which
a landing cannot descend faster than. A run stops as soon as the samples are in, or as
soon as the outcome is certain (the running sum already exceeds ``iterations``·T_s, or
more than half the samples are over T_s), which bounds each evaluation's time. The cascade
runs paced in real time (each iteration starts T_s after the previous one), so its outer
thread has the wall time it has on a vehicle; the other algorithms run back to back.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from collections.abc import Callable

import numpy as np

from ..config import Config
from ..record.stats import sample_stats, timing_stats
from ..sim.simulator import simulate
from .pacing import Pacer
from .solve_clock import SolveClock

OUTER_UAV_PROBLEMS = ("distributed_uav", "vertical")
ITERATION_STATS = ("mean", "median", "p99", "max")


@dataclass(frozen=True)
class Target:
    """One searched horizon: ``quantity`` is 'horizon' (N), 'inner' (N_in) or 'outer' (N)."""

    algorithm: str
    quantity: str

    @property
    def key(self) -> str:
        return self.algorithm if self.quantity == "horizon" else f"{self.algorithm}_{self.quantity}"

    @property
    def label(self) -> str:
        return self.algorithm if self.quantity == "horizon" else f"{self.algorithm} ({self.quantity})"


def targets_for(algorithms: list[str]) -> list[Target]:
    out = []
    for algorithm in algorithms:
        if algorithm == "cascade":
            out += [Target("cascade", "inner"), Target("cascade", "outer")]
        else:
            out.append(Target(algorithm, "horizon"))
    return out


@dataclass
class HorizonSettings:
    rate: float = 20.0
    iterations: int = 100
    warmup: int = 10
    start: int = 50
    """First horizon of the exponential bracketing."""
    starts: dict[str, int] = field(default_factory=dict)
    """First horizon of the sparse sweeps by target key (``distributed``, ``cascade_outer``,
    ...), overriding ``start`` (a previous run's maximum: its doubling is the next probe, so
    large-N compiles are few); the condensed baseline always starts at ``start``."""
    max_n: int = 20_000
    baseline_max_n: int = 3_000
    tolerance: float = 0.02
    """Bisection stops when the bracket is narrower than this fraction of N."""
    budget_s: float | None = None
    """Per-target time budget of the sparse sweep (None: unbounded)."""
    baseline_budget_s: float | None = 900.0
    """Per-target time budget of the condensed sweep (its solves grow ~N²–N³)."""
    fig5_horizon: int = 193
    clock: str = "wall"
    """'wall': the paper's criterion on wall times; 'cpu': on the CPU time of the UAV's QP
    solves per step (per outer cycle for the cascade's outer target), the solving threads'
    (:mod:`.solve_clock`) — what a dedicated machine would show of them on a shared one; the
    agent's work outside the solves is not in it."""
    targets: tuple[str, ...] = ()
    """Target keys to sweep (``cascade_outer``, ...); empty: every target of the algorithms."""

    @property
    def sample_time(self) -> float:
        return 1.0 / self.rate


def quick_settings(rate: float = 20.0) -> HorizonSettings:
    """Tiny horizons and few iterations: runs end to end in seconds (tests, smoke checks)."""
    return HorizonSettings(rate=rate, iterations=5, warmup=2, start=8, max_n=16,
                           baseline_max_n=8, tolerance=0.5, budget_s=60, baseline_budget_s=30,
                           fig5_horizon=12)


def steps_needed(target: Target, config: Config, settings: HorizonSettings) -> int:
    if target.quantity == "outer":
        c = config.outer_period
        return c * (_outer_warmup(c, settings) + settings.iterations + 1) + 1
    return settings.warmup + settings.iterations


def _outer_warmup(period: int, settings: HorizonSettings) -> int:
    """Outer solves skipped before the timed ones: as many as fit in the warm-up steps."""
    return max(1, math.ceil(settings.warmup / period))


def configure(config: Config, target: Target, horizon: int, settings: HorizonSettings,
              fixed: dict | None = None) -> Config:
    """The landing run's config: the rate, the horizon under test, the start altitude.

    The config requires outer N ≥ N_in: an inner sweep past the fixed outer horizon raises
    it to N_in, an outer sweep below the fixed N_in lowers N_in to N (both in the report)."""
    key = {"horizon": "horizon", "inner": "inner_horizon", "outer": "outer_horizon"}[
        target.quantity]
    overrides = {"algorithm": target.algorithm, "sample_time": settings.sample_time,
                 **(fixed or {}), key: int(horizon)}
    if target.quantity == "inner":
        outer = overrides.get("outer_horizon") or config.plan_horizon("cascade")
        overrides["outer_horizon"] = max(outer, int(horizon))
    elif target.quantity == "outer":
        overrides["inner_horizon"] = min(overrides.get("inner_horizon", config.inner_horizon),
                                         int(horizon))
    c = config.with_overrides(overrides)
    steps = steps_needed(target, c, settings)
    max_descent = abs(min(c.uav.vertical.speed_bounds))
    position = list(c.initial.uav.position)
    position[2] = max(position[2], max_descent * steps * c.sample_time)
    return c.with_overrides({"initial.uav.position": position,
                             "duration_s": max(c.duration_s, 2.0 * steps * c.sample_time)})


class _RecordingFactory:
    """Wraps a solver factory; keeps each problem's solve times (for early decisions): wall
    (the backend's solve_time_s) or, with ``cpu``, the solving thread's CPU time."""

    def __init__(self, factory, cpu: bool = False):
        self.factory = factory
        self.cpu = cpu
        self.times: dict[str, list[float]] = {}
        self.iterations: dict[str, list[int]] = {}

    def __call__(self, name: str, horizon: int):
        solver = self.factory(name, horizon)
        times = self.times.setdefault(name, [])
        iterations = self.iterations.setdefault(name, [])
        solve = solver.solve

        def timed(theta):
            began = time.thread_time()
            result = solve(theta)
            times.append(time.thread_time() - began if self.cpu else result.solve_time_s)
            iterations.append(result.iterations)
            return result

        solver.solve = timed
        return solver


class _Monitor:
    """The ``stop`` hook of one run: real-time pacing, the step limit, early decisions."""

    def __init__(self, target: Target, config: Config, settings: HorizonSettings,
                 recorder: _RecordingFactory, clock: SolveClock | None = None):
        self.target, self.settings, self.recorder = target, settings, recorder
        self.clock = clock
        self.usv_ms: list[float] = []
        self.Ts = config.sample_time
        self.c = config.outer_period
        self.limit = steps_needed(target, config, settings)
        self.pace = Pacer(self.Ts) if target.algorithm == "cascade" else None
        self.decided: str | None = None
        self.uav_ms: list[float] = []

    def __call__(self, row: dict) -> bool:
        self.take(row)
        if self.pace:
            self.pace((row["uav_ms"] + row["usv_ms"]) / 1e3)
        if row["step"] + 1 >= self.limit:
            return True
        self.decided = self._decided()
        return self.decided is not None

    def take(self, row: dict | None) -> None:
        """One step's UAV and USV times: the row's wall times, or the solves' CPU times
        (``row`` None: the last step, whose row ``stop`` does not see)."""
        if self.clock is not None:
            cpu = self.clock.take()
            self.uav_ms.append(cpu["uav"])
            self.usv_ms.append(cpu["usv"])
        elif row is not None:
            self.uav_ms.append(row["uav_ms"])
            self.usv_ms.append(row["usv_ms"])

    def _decided(self) -> str | None:
        """A reason when the criterion is already certain to fail."""
        n, w = self.settings.iterations, self.settings.warmup
        checks = [("per-step", np.array(self.uav_ms[w:w + n]) / 1e3, self.Ts)]
        if self.target.quantity == "outer":
            checks.append(("outer", self.outer_cycle_times(), self.c * self.Ts))
        for name, samples, budget in checks:
            if samples.sum() > n * budget:
                return f"{name} mean certain to exceed {budget * 1e3:.0f} ms"
            if (samples > budget).sum() >= n // 2 + 1:
                return f"{name} median certain to exceed {budget * 1e3:.0f} ms"
        return None

    def outer_cycle_times(self) -> np.ndarray:
        """Lower bounds of the outer compute times: the two UAV outer solves per cycle."""
        h, v = (self.recorder.times.get(name, []) for name in OUTER_UAV_PROBLEMS)
        cycles = min(len(h), len(v))
        # The first outer solve (step 0) runs inline, before the timed outer loop.
        first = 1 + _outer_warmup(self.c, self.settings)
        return np.add(h[:cycles], v[:cycles])[first:first + self.settings.iterations]


@dataclass
class Evaluation:
    N: int
    ok: bool
    reason: str
    samples: int
    steps: int
    wall_s: float
    uav_ms: dict
    usv_ms: dict
    outer_ms: dict | None = None
    usv_outer_ms: dict | None = None
    qp_failures: dict = field(default_factory=dict)
    start_altitude_m: float = 0.0
    uav_samples_ms: list[float] = field(default_factory=list)
    outer_samples_ms: list[float] = field(default_factory=list)
    qp_iterations: dict = field(default_factory=dict)
    """Solver iterations per problem over the run's solves (mean / median / p99 / max): what
    the memory-bandwidth bound of ``bench bandwidth`` is multiplied by."""

    def to_json(self) -> dict:
        return dict(vars(self))


def _criterion(samples: np.ndarray, budget_ms: float) -> bool:
    return samples.size > 0 and samples.mean() < budget_ms and float(np.median(samples)) < budget_ms


def evaluate(config: Config, target: Target, horizon: int, factory_for: Callable[[Config], Callable],
             settings: HorizonSettings, fixed: dict | None = None) -> Evaluation:
    """Run one landing at ``horizon`` and apply the criterion (see the module docstring)."""
    cfg = configure(config, target, horizon, settings, fixed)
    cpu = settings.clock == "cpu"
    clock = SolveClock(factory_for(cfg), cfg, target.algorithm) if cpu else None
    recorder = _RecordingFactory(clock or factory_for(cfg), cpu)
    monitor = _Monitor(target, cfg, settings, recorder, clock)
    began = time.perf_counter()
    run = simulate(cfg, target.algorithm, solvers=recorder, stop=monitor)
    monitor.take(None)
    wall = time.perf_counter() - began
    n, w = settings.iterations, settings.warmup
    rows = run.rows[:-1]
    uav = np.array(monitor.uav_ms[w:w + n])
    usv = np.array(monitor.usv_ms[w:w + n])
    evaluation = Evaluation(int(horizon), False, "", int(uav.size), len(rows), wall,
                            timing_stats(uav), timing_stats(usv),
                            qp_failures=run.summary["qp_failures"],
                            start_altitude_m=float(cfg.initial.uav.position[2]),
                            uav_samples_ms=[round(float(v), 4) for v in uav],
                            qp_iterations={name: sample_stats(its, ITERATION_STATS)
                                           for name, its in sorted(recorder.iterations.items())})
    ok = _criterion(uav, cfg.sample_time * 1e3)
    reason = "per-step" if target.quantity != "outer" else "inner per-step"
    if target.algorithm == "cascade" and not _add_outer(evaluation, run, cfg, target, settings,
                                                        monitor if cpu else None):
        ok, reason = False, "outer" if ok else reason
    return _verdict(evaluation, bool(ok), reason, monitor.decided, n)


def _add_outer(evaluation: Evaluation, run, cfg: Config, target: Target,
               settings: HorizonSettings, cpu: _Monitor | None = None) -> bool:
    """The cascade's outer compute times (with ``cpu``: the UAV's two outer solves' CPU time
    per cycle); False when the outer target misses c·T_s."""
    n, wo = settings.iterations, _outer_warmup(cfg.outer_period, settings)
    outer = (np.array(run.counters["uav"]["outer_compute_s"][wo:wo + n]) if cpu is None
             else cpu.outer_cycle_times()) * 1e3
    usv_outer = np.array(run.counters["usv"]["outer_compute_s"][wo:wo + n]) * 1e3
    evaluation.outer_ms = timing_stats(outer)
    evaluation.usv_outer_ms = timing_stats(usv_outer)
    evaluation.outer_samples_ms = [round(float(v), 4) for v in outer]
    if target.quantity != "outer":
        return True
    evaluation.samples = int(outer.size)
    return _criterion(outer, cfg.outer_period * cfg.sample_time * 1e3)


def _verdict(evaluation: Evaluation, ok: bool, reason: str, decided: str | None,
             expected: int) -> Evaluation:
    if decided:
        evaluation.ok, evaluation.reason = False, f"stopped early: {decided}"
    elif evaluation.samples < expected:
        evaluation.ok = False
        evaluation.reason = f"only {evaluation.samples} of {expected} iterations before touchdown"
    else:
        evaluation.ok = ok
        evaluation.reason = "meets the criterion" if ok else f"{reason} mean or median over budget"
    return evaluation
