"""Landing outcomes over seeds: algorithm × scenario, each flown with K world seeds.

A thin loop (the campaigns work builds the general runner): for every scenario and algorithm,
simulate seeds 0..K−1 (the seed drives the links and, through named streams, the sea, wind
and sensors) and aggregate the summaries into one table row.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable

import numpy as np

from ..config import load_config
from ..sim.simulator import simulate, single_threaded_blas

COLUMNS = ("scenario", "algorithm", "runs", "landed %", "not landed (why)",
           "runs with violation", "worst margin (m)", "rel. speed p50 / p95 (m/s)",
           "distance p95 (m)", "x real time (wall / CPU)")


def seed_summaries(scenario: str, algorithm: str, seeds: int, backend: str,
                   solver_dir: str | None = None, progress: Callable = lambda: None) -> list:
    base = load_config(scenario)
    summaries = []
    for seed in range(seeds):
        cpu = time.process_time()
        with single_threaded_blas():
            summary = simulate(base.with_overrides({"seed": seed}), algorithm, backend,
                               solver_dir).summary
        # CPU time of this process: on a shared machine the wall clock measures the load.
        summaries.append({**summary.to_dict(), "cpu_s": time.process_time() - cpu})
        progress()
    return summaries


def aggregate(scenario: str, algorithm: str, summaries: list) -> dict:
    """One table row from the runs of one scenario and algorithm."""
    touched = [s for s in summaries if s["touched_down"]]
    speeds = [s["touchdown_relative_speed_mps"] for s in touched]
    distances = [s["touchdown_distance_m"] for s in touched]
    failures: dict[str, int] = {}
    for s in summaries:
        if not s["landed"]:
            failures[s["touchdown_outcome"] or "no touchdown"] = failures.get(
                s["touchdown_outcome"] or "no touchdown", 0) + 1
    margins = [s["min_safety_margin_m"] for s in summaries if s["min_safety_margin_m"] is not None]
    wall = sum(s["wall_s"] or 0.0 for s in summaries)
    cpu = sum(s.get("cpu_s", 0.0) for s in summaries)
    simulated = sum(s["simulated_s"] for s in summaries)
    return {
        "scenario": scenario.rsplit("/", 1)[-1].removesuffix(".yaml"), "algorithm": algorithm,
        "runs": len(summaries),
        "landed_pct": 100.0 * np.mean([s["landed"] for s in summaries]),
        "failures": failures,
        "violation_runs": sum(s["safety_violation_steps"] > 0 for s in summaries),
        "worst_margin_m": min(margins) if margins else None,
        "speed_p50": float(np.percentile(speeds, 50)) if speeds else None,
        "speed_p95": float(np.percentile(speeds, 95)) if speeds else None,
        "distance_p95": float(np.percentile(distances, 95)) if distances else None,
        "realtime_factor": simulated / wall if wall else None,
        "cpu_realtime_factor": simulated / cpu if cpu else None,
    }


def seed_rows(scenarios: Iterable[str], algorithms: Iterable[str], seeds: int, backend: str,
              solver_dir: str | None = None, progress: Callable = lambda: None) -> list[dict]:
    return [aggregate(scenario, algorithm,
                      seed_summaries(scenario, algorithm, seeds, backend, solver_dir, progress))
            for scenario in scenarios for algorithm in algorithms]


def _fmt(value, digits: int = 2) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def format_markdown(rows: list[dict]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for r in rows:
        why = ", ".join(f"{n} {k}" for k, n in sorted(r["failures"].items())) or "–"
        cells = [r["scenario"], r["algorithm"], str(r["runs"]), _fmt(r["landed_pct"], 0), why,
                 str(r["violation_runs"]), _fmt(r["worst_margin_m"], 3),
                 f"{_fmt(r['speed_p50'], 3)} / {_fmt(r['speed_p95'], 3)}",
                 _fmt(r["distance_p95"], 3),
                 f"{_fmt(r['realtime_factor'], 1)} / {_fmt(r['cpu_realtime_factor'], 1)}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
