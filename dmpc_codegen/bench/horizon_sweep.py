"""The sweeps of ``bench horizon``: the largest horizon per target, and the Fig. 5 samples.

For the cascade two horizons are searched, each with the other one held at its configured
value; a cascade needs N ≥ N_in (the inner problems track the outer plan; configs reject
less), so the ``inner`` sweep runs with outer N = max(configured N, N_in) and the ``outer``
sweep with N_in = min(configured N_in, N) (:func:`sweep_description` labels the table).
"""

from __future__ import annotations

from collections.abc import Callable

from ..config import Config
from .horizon_evaluation import Evaluation, HorizonSettings, Target, evaluate
from .search import find_max_horizon

PAPER_MAX_N = {"centralized": 193, "distributed": 244, "cascade_outer": 340, "cascade_inner": 211}
"""The paper's 20 Hz horizons (Sect. 4, Intel NUC 7i7BNB, condensed QPs, OSQP from Python)."""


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

    start = settings.start if baseline else settings.starts.get(target.key, settings.start)
    result = find_max_horizon(meets, start=start, floor=floor,
                              cap=settings.baseline_max_n if baseline else settings.max_n,
                              tolerance=settings.tolerance,
                              budget_s=settings.baseline_budget_s if baseline else settings.budget_s)
    at_max = next((e for e in evaluations if result.max_n == e.N), None)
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
