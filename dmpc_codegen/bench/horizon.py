"""Horizon scaling, measured the paper's way (Sect. 4) on real closed-loop landings.

``bench horizon`` in three parts: :mod:`.horizon_evaluation` (one timed landing at one
horizon and the criterion: mean and median of 100 consecutive iterations below T_s),
:mod:`.horizon_sweep` (the largest horizon per target by bracketing and bisection, the
Fig. 5 samples) and :mod:`.horizon_report` (table, horizon.json, figures). This module runs
the whole benchmark for every formulation side by side and re-exports the parts' API.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from ..config import Config
from .horizon_evaluation import (Evaluation, HorizonSettings, Target, configure, evaluate,
                                 quick_settings, steps_needed, targets_for)
from .horizon_report import format_table, machine_info, write_outputs
from .horizon_sweep import (PAPER_MAX_N, add_ratios, fig5_runs, fixed_horizons, sweep,
                            sweep_description)

__all__ = ["Evaluation", "FORMULATIONS", "HorizonSettings", "PAPER_MAX_N", "Target",
           "add_ratios", "configure", "evaluate", "fig5_runs", "fixed_horizons",
           "format_table", "formulation_factories", "machine_info", "quick_settings",
           "run_benchmark", "steps_needed", "sweep", "sweep_description", "targets_for",
           "write_outputs"]

FORMULATIONS = ("sparse", "sparse+shift", "condensed")
"""sparse: the agents' QPs with OSQP's plain warm start; sparse+shift: the same with shifted
warm starts (:mod:`dmpc_codegen.backends.warm_start`, what the agents run by default);
condensed: the paper's formulation (baseline)."""


def _with_shift(config: Config, shift: bool) -> Config:
    return config.with_overrides({"solver.shift_warm_start": shift})


def formulation_factories(backend: str, baseline: str | None, solver_dir=None,
                          warm_starts: tuple[str, ...] = ("previous",)) -> dict:
    """formulation name ──► (config ──► solver factory): sparse on ``backend``, the baseline."""
    from ..backends import solver_factory
    from .condensed import condensed_factory

    def sparse(cfg: Config, shift: bool):
        if backend == "compiled":
            from .compiled_factory import generating_factory
            return generating_factory(_with_shift(cfg, shift), solver_dir)
        return solver_factory(backend, _with_shift(cfg, shift), solver_dir)

    factories = {}
    if "previous" in warm_starts:
        factories["sparse"] = lambda cfg: sparse(cfg, False)
    if "shifted" in warm_starts:
        factories["sparse+shift"] = lambda cfg: sparse(cfg, True)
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
    started, began = time.time(), time.perf_counter()
    targets = [t for t in targets_for(algorithms) if not settings.targets
               or t.key in settings.targets]
    swept = {t.key for t in targets}  # a one-horizon target's key is its algorithm's name
    fig5_algorithms = [a for a in ("centralized", "distributed") if a in swept]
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
            "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(started)),
            "elapsed_s": time.perf_counter() - began,
            "results": results, "fig5": fig5}
