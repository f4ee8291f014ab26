"""Horizon scaling, measured the paper's way (Sect. 4) on real closed-loop landings.

One *evaluation* runs the nominal landing (the algorithm's agents, the plant and the links of
:func:`dmpc_codegen.sim.simulator.simulate`) at one horizon and times every iteration: the
UAV side (``agent.step``: all QP updates and solves, d̄/b̄, commands) and the USV side
separately. After ``warmup`` iterations it takes ``iterations`` consecutive ones; the horizon
meets the criterion when their mean and median are both below T_s = 1/rate. For the cascade
two horizons are searched, each with the other one held at its configured value; a cascade
needs N ≥ N_in (the inner problems track the outer plan), so:

- ``inner``: N_in, with the outer N = max(configured N, N_in); criterion on the UAV's
  per-step (inner) iteration time, which includes waiting for an outer result that is late;
- ``outer``: the outer N, with N_in = min(configured N_in, N); criterion on the outer compute time
  (problems (3) + (2) on the UAV, from ``counters()['outer_compute_s']``) within c·T_s over
  ``iterations`` consecutive outer solves, and on the per-step time as well (the whole loop
  must keep its rate).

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
import platform
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..config import Config
from ..sim.simulator import simulate
from ..record.stats import timing_stats
from .search import find_max_horizon

PAPER_MAX_N = {"centralized": 193, "distributed": 244, "cascade_outer": 340, "cascade_inner": 211}
"""The paper's 20 Hz horizons (Sect. 4, Intel NUC 7i7BNB, condensed QPs, OSQP from Python)."""

OUTER_UAV_PROBLEMS = ("distributed_uav", "vertical")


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
    max_n: int = 20_000
    baseline_max_n: int = 3_000
    tolerance: float = 0.02
    """Bisection stops when the bracket is narrower than this fraction of N."""
    budget_s: float | None = None
    """Per-target time budget of the sparse sweep (None: unbounded)."""
    baseline_budget_s: float | None = 900.0
    """Per-target time budget of the condensed sweep (its solves grow ~N²–N³)."""
    fig5_horizon: int = 193

    @property
    def sample_time(self) -> float:
        return 1.0 / self.rate


def quick_settings(rate: float = 20.0) -> HorizonSettings:
    """Tiny horizons and few iterations: runs end to end in seconds (tests, smoke checks)."""
    return HorizonSettings(rate=rate, iterations=5, warmup=2, start=8, max_n=16,
                           baseline_max_n=8, tolerance=0.5, budget_s=60, baseline_budget_s=30,
                           fig5_horizon=12)


# ── one evaluation ──────────────────────────────────────────────────────────────────────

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
    """Wraps a solver factory; keeps each problem's solve times (for early decisions)."""

    def __init__(self, factory):
        self.factory = factory
        self.times: dict[str, list[float]] = {}

    def __call__(self, name: str, horizon: int):
        solver = self.factory(name, horizon)
        times = self.times.setdefault(name, [])
        solve = solver.solve

        def timed(theta):
            result = solve(theta)
            times.append(result.solve_time_s)
            return result

        solver.solve = timed
        return solver


class _Monitor:
    """The ``stop`` hook of one run: real-time pacing, the step limit, early decisions."""

    def __init__(self, target: Target, config: Config, settings: HorizonSettings,
                 recorder: _RecordingFactory):
        self.target, self.settings, self.recorder = target, settings, recorder
        self.Ts = config.sample_time
        self.c = config.outer_period
        self.limit = steps_needed(target, config, settings)
        self.pace = target.algorithm == "cascade"
        self.next_start: float | None = None
        self.decided: str | None = None
        self.uav_ms: list[float] = []

    def __call__(self, row: dict) -> bool:
        self.uav_ms.append(row["uav_ms"])
        if self.pace:
            self._sleep(row)
        if row["step"] + 1 >= self.limit:
            return True
        self.decided = self._decided()
        return self.decided is not None

    def _sleep(self, row: dict) -> None:
        now = time.perf_counter()
        if self.next_start is None:
            self.next_start = now - (row["uav_ms"] + row["usv_ms"]) / 1e3
        self.next_start += self.Ts
        if self.next_start > now:
            time.sleep(self.next_start - now)
        else:
            self.next_start = now  # overran: start the next iteration at once, no catch-up

    def _decided(self) -> str | None:
        """A reason when the criterion is already certain to fail."""
        n, w = self.settings.iterations, self.settings.warmup
        checks = [("per-step", np.array(self.uav_ms[w:w + n]) / 1e3, self.Ts)]
        if self.target.quantity == "outer":
            checks.append(("outer", self._outer_cycle_times(), self.c * self.Ts))
        for name, samples, budget in checks:
            if samples.sum() > n * budget:
                return f"{name} mean certain to exceed {budget * 1e3:.0f} ms"
            if (samples > budget).sum() >= n // 2 + 1:
                return f"{name} median certain to exceed {budget * 1e3:.0f} ms"
        return None

    def _outer_cycle_times(self) -> np.ndarray:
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

    def to_json(self) -> dict:
        return dict(vars(self))


def _criterion(samples: np.ndarray, budget_ms: float) -> bool:
    return samples.size > 0 and samples.mean() < budget_ms and float(np.median(samples)) < budget_ms


def evaluate(config: Config, target: Target, horizon: int, factory_for: Callable[[Config], Callable],
             settings: HorizonSettings, fixed: dict | None = None) -> Evaluation:
    """Run one landing at ``horizon`` and apply the criterion (see the module docstring)."""
    cfg = configure(config, target, horizon, settings, fixed)
    recorder = _RecordingFactory(factory_for(cfg))
    monitor = _Monitor(target, cfg, settings, recorder)
    began = time.perf_counter()
    run = simulate(cfg, target.algorithm, solvers=recorder, stop=monitor)
    wall = time.perf_counter() - began
    n, w = settings.iterations, settings.warmup
    rows = run.rows[:-1]
    uav = np.array([r["uav_ms"] for r in rows[w:w + n]])
    usv = np.array([r["usv_ms"] for r in rows[w:w + n]])
    deadline_ms = cfg.sample_time * 1e3
    evaluation = Evaluation(int(horizon), False, "", int(uav.size), len(rows), wall,
                            timing_stats(uav), timing_stats(usv),
                            qp_failures=run.summary["qp_failures"],
                            start_altitude_m=float(cfg.initial.uav.position[2]),
                            uav_samples_ms=[round(float(v), 4) for v in uav])
    ok = _criterion(uav, deadline_ms)
    reason = "per-step" if target.quantity != "outer" else "inner per-step"
    expected = n
    if target.algorithm == "cascade":
        wo = _outer_warmup(cfg.outer_period, settings)
        outer = np.array(run.counters["uav"]["outer_compute_s"][wo:wo + n]) * 1e3
        usv_outer = np.array(run.counters["usv"]["outer_compute_s"][wo:wo + n]) * 1e3
        evaluation.outer_ms = timing_stats(outer)
        evaluation.usv_outer_ms = timing_stats(usv_outer)
        evaluation.outer_samples_ms = [round(float(v), 4) for v in outer]
        if target.quantity == "outer":
            outer_ok = _criterion(outer, cfg.outer_period * deadline_ms)
            if not outer_ok:
                reason = "outer"
            ok = ok and outer_ok
            evaluation.samples = int(outer.size)
    if monitor.decided:
        evaluation.ok, evaluation.reason = False, f"stopped early: {monitor.decided}"
        return evaluation
    if evaluation.samples < expected:
        evaluation.ok = False
        evaluation.reason = f"only {evaluation.samples} of {expected} iterations before touchdown"
        return evaluation
    evaluation.ok = bool(ok)
    evaluation.reason = "meets the criterion" if ok else f"{reason} mean or median over budget"
    return evaluation


# ── the sweep ───────────────────────────────────────────────────────────────────────────

def fixed_horizons(target: Target, config: Config, settings: HorizonSettings, quick: bool) -> dict:
    """The other cascade horizon, held at its configured value while one is searched (moved
    where the config's N ≥ N_in requires it: see :func:`configure`, :func:`sweep_description`)."""
    if target.algorithm != "cascade":
        return {}
    if target.quantity == "inner":
        outer = config.outer_horizon or config.horizon
        return {"outer_horizon": min(outer, settings.max_n) if quick else outer}
    return {"inner_horizon": min(config.inner_horizon, settings.max_n) if quick
            else config.inner_horizon}


def sweep(config: Config, target: Target, formulation: str, factory_for, settings: HorizonSettings,
          quick: bool = False, report: Callable[[str], None] = lambda line: None) -> dict:
    """Search the largest horizon of ``target`` for one formulation; all evaluations kept."""
    baseline = formulation == "condensed"
    fixed = fixed_horizons(target, config, settings, quick)
    evaluations: list[Evaluation] = []
    # Cascade horizons hold N ≥ N_in ≥ c (config rules): neither search goes below c.
    floor = max(2, config.outer_period) if target.algorithm == "cascade" else 2

    def meets(n: int) -> bool:
        e = evaluate(config, target, n, factory_for, settings, fixed)
        evaluations.append(e)
        stats = e.outer_ms if target.quantity == "outer" else e.uav_ms
        report(f"{target.label:<21} {formulation:<9} N={n:<6} "
               f"mean {_fmt(stats['mean'])} median {_fmt(stats['median'])} ms  "
               f"{'ok ' if e.ok else 'no '} ({e.reason}; {e.wall_s:.1f} s)")
        return e.ok

    result = find_max_horizon(meets, start=settings.start, floor=floor,
                              cap=settings.baseline_max_n if baseline else settings.max_n,
                              tolerance=settings.tolerance,
                              budget_s=settings.baseline_budget_s if baseline else settings.budget_s)
    at_max = next((e for e in evaluations if e.N == result.max_n), None)
    return {"algorithm": target.algorithm, "quantity": target.quantity, "key": target.key,
            "label": target.label, "formulation": formulation, "fixed": fixed,
            "sweeps": sweep_description(target, fixed),
            "max_n": result.max_n, "capped": result.capped,
            "budget_exhausted": result.budget_exhausted, "bracket": list(result.bracket),
            "paper_n": PAPER_MAX_N[target.key],
            "at_max": at_max.to_json() if at_max else None,
            "evaluations": [e.to_json() for e in evaluations]}


def sweep_description(target: Target, fixed: dict) -> str:
    """What one sweep varies and what it holds, as the table labels it."""
    if target.quantity == "inner":
        return f"N_in, outer N = max({fixed['outer_horizon']}, N_in)"
    if target.quantity == "outer":
        return f"outer N, N_in = min({fixed['inner_horizon']}, N)"
    return "N"


def _fmt(value) -> str:
    return "   n/a" if value is None else f"{value:6.2f}"


def fig5_runs(config: Config, formulations: dict, settings: HorizonSettings,
              algorithms=("centralized", "distributed"),
              report: Callable[[str], None] = lambda line: None) -> dict:
    """The Fig. 5 analogue: iteration-time samples at N = fig5_horizon, per formulation."""
    out: dict = {}
    for formulation, factory_for in formulations.items():
        for algorithm in algorithms:
            e = evaluate(config, Target(algorithm, "horizon"), settings.fig5_horizon,
                         factory_for, settings)
            report(f"fig5 {algorithm:<11} {formulation:<9} N={settings.fig5_horizon}: "
                   f"mean {_fmt(e.uav_ms['mean'])} median {_fmt(e.uav_ms['median'])} ms")
            out.setdefault(formulation, {})[algorithm] = e.to_json()
    return out


def add_ratios(results: list[dict]) -> None:
    """Ratio of each max N to the condensed baseline's (same target, same run) and the paper's."""
    baseline = {r["key"]: r["max_n"] for r in results if r["formulation"] == "condensed"}
    for r in results:
        base = baseline.get(r["key"])
        r["ratio_to_baseline"] = (r["max_n"] / base) if r["max_n"] and base else None
        r["ratio_to_paper"] = (r["max_n"] / r["paper_n"]) if r["max_n"] else None


def machine_info() -> dict:
    import casadi  # noqa: PLC0415
    import os  # noqa: PLC0415

    import osqp  # noqa: PLC0415
    return {"platform": platform.platform(), "processor": platform.processor(),
            "cpu_count": os.cpu_count(), "python": platform.python_version(),
            "osqp": osqp.__version__, "casadi": casadi.__version__,
            "loadavg": list(os.getloadavg()) if hasattr(os, "getloadavg") else None}


def format_table(results: list[dict], backend: str) -> str:
    lines = ["| algorithm | formulation | backend | max N | × condensed | × paper (paper N) | "
             "time at max N, mean / median (ms) | USV side, mean / median (ms) |",
             "|---|---|---|---:|---:|---:|---:|---:|"]
    for r in results:
        e = r["at_max"] or {}
        stats = (e.get("outer_ms") if r["quantity"] == "outer" else e.get("uav_ms")) or {}
        usv = (e.get("usv_outer_ms") if r["quantity"] == "outer" else e.get("usv_ms")) or {}
        max_n = "none" if r["max_n"] is None else str(r["max_n"])
        if r["capped"]:
            max_n = f"≥ {max_n} (cap)"
        elif r["budget_exhausted"]:
            max_n = f"{max_n} (budget)"
        label = r["label"]
        if r["fixed"]:
            target = Target(r["algorithm"], r["quantity"])
            label += f" ({r.get('sweeps') or sweep_description(target, r['fixed'])})"
        ratio_b = "—" if r.get("ratio_to_baseline") is None else f"{r['ratio_to_baseline']:.1f}×"
        ratio_p = "—" if r.get("ratio_to_paper") is None else f"{r['ratio_to_paper']:.2f}×"
        lines.append(f"| {label} | {r['formulation']} | {'python' if r['formulation'] == 'condensed' else backend} | "
                     f"{max_n} | {ratio_b} | {ratio_p} ({r['paper_n']}) | "
                     f"{_pair(stats)} | {_pair(usv)} |")
    return "\n".join(lines)


def _pair(stats: dict) -> str:
    if not stats or stats.get("mean") is None:
        return "—"
    return f"{stats['mean']:.1f} / {stats['median']:.1f}"


# ── the whole benchmark ─────────────────────────────────────────────────────────────────

FORMULATIONS = ("sparse", "sparse+shift", "condensed")
"""sparse: the agents' QPs with OSQP's plain warm start; sparse+shift: the same with shifted
warm starts (:mod:`dmpc_codegen.backends.warm_start`, what the agents run by default);
condensed: the paper's formulation (baseline)."""


def _plain_warm_start(config: Config) -> Config:
    return config.with_overrides({"solver.shift_warm_start": False})


def formulation_factories(backend: str, baseline: str | None, solver_dir=None,
                          warm_starts: tuple[str, ...] = ("previous",)) -> dict:
    """formulation name ──► (config ──► solver factory): sparse on ``backend``, the baseline."""
    from ..backends import solver_factory  # noqa: PLC0415
    from ..backends.warm_start import shifted_factory  # noqa: PLC0415
    from .condensed import condensed_factory  # noqa: PLC0415

    if backend == "compiled":
        from .compiled_factory import generating_factory  # noqa: PLC0415
        sparse = lambda cfg: generating_factory(cfg, solver_dir)  # noqa: E731
    else:
        # Plain warm starts here: "sparse+shift" adds the shift explicitly.
        sparse = lambda cfg: solver_factory(backend, _plain_warm_start(cfg), solver_dir)  # noqa: E731
    factories = {}
    if "previous" in warm_starts:
        factories["sparse"] = sparse
    if "shifted" in warm_starts:
        factories["sparse+shift"] = lambda cfg: shifted_factory(sparse(cfg))
    if baseline == "condensed":
        factories["condensed"] = condensed_factory
    return factories


def run_benchmark(config: Config, algorithms: list[str], backend: str = "python",
                  baseline: str | None = "condensed", settings: HorizonSettings | None = None,
                  quick: bool = False, solver_dir=None, warm_starts: tuple[str, ...] = ("previous",),
                  report: Callable[[str], None] = lambda line: None,
                  advance: Callable[[int, int], None] = lambda done, total: None) -> dict:
    """Every target for every formulation, then the Fig. 5 runs: the horizon.json content.

    ``report`` gets one line per evaluation; ``advance(done, total)`` counts the sweeps.
    """
    settings = settings or HorizonSettings()
    factories = formulation_factories(backend, baseline, solver_dir, warm_starts)
    began = time.perf_counter()
    targets = targets_for(algorithms)
    fig5_algorithms = [a for a in ("centralized", "distributed") if a in algorithms]
    # Fig. 5 compares the formulations: one sparse variant (the agents' default if run).
    sparse_key = "sparse" if "sparse" in factories else "sparse+shift"
    fig5_factories = {k: v for k, v in factories.items() if k in (sparse_key, "condensed")}
    total = len(targets) * len(factories) + (1 if fig5_algorithms else 0)
    results = []
    for target in targets:
        for formulation, factory_for in factories.items():
            results.append(sweep(config, target, formulation, factory_for, settings, quick, report))
            advance(len(results), total)
    add_ratios(results)
    fig5 = fig5_runs(config, fig5_factories, settings, fig5_algorithms, report) if fig5_algorithms else {}
    advance(total, total)
    return {"backend": backend, "baseline": baseline, "quick": quick,
            "warm_starts": list(warm_starts),
            "rate_hz": settings.rate, "deadline_ms": settings.sample_time * 1e3,
            "outer_period": config.outer_period,
            "outer_budget_ms": config.outer_period * settings.sample_time * 1e3,
            "settings": dict(vars(settings)), "machine": machine_info(),
            "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(time.time() - (time.perf_counter() - began))),
            "elapsed_s": time.perf_counter() - began,
            "results": results, "fig5": fig5}


def write_outputs(data: dict, out_dir, command: str | None = None) -> dict:
    """horizon.json, horizon.md (the table), horizon_scaling.png, fig5_histogram.png."""
    import json  # noqa: PLC0415
    from pathlib import Path  # noqa: PLC0415

    from .horizon_plots import plot_fig5, plot_scaling  # noqa: PLC0415 (matplotlib)

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if command:
        data["command"] = command
    paths = {"json": out / "horizon.json", "table": out / "horizon.md",
             "scaling_plot": out / "horizon_scaling.png", "fig5_plot": out / "fig5_histogram.png"}
    paths["json"].write_text(json.dumps(data, indent=1) + "\n")
    table = format_table(data["results"], data["backend"])
    header = [f"# Horizon scaling at {data['rate_hz']:g} Hz", "",
              f"Criterion: mean and median of {data['settings']['iterations']} consecutive UAV "
              f"iterations < {data['deadline_ms']:.0f} ms (cascade outer: compute < "
              f"{data['outer_budget_ms']:.0f} ms = c·T_s, and per-step < T_s).", ""]
    if command:
        header += [f"Command: `{command}`", ""]
    paths["table"].write_text("\n".join(header) + table + "\n")
    plot_scaling(data, paths["scaling_plot"])
    plot_fig5(data, paths["fig5_plot"])
    return {k: str(v) for k, v in paths.items()}
