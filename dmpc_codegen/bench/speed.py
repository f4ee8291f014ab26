"""Simulation speed: × real time of whole landings, scenarios interleaved in one process.

Each landing is timed as a whole ``simulate()`` call (agents and solvers built, the loop,
the summary) in CPU time of this process and in wall time, with BLAS limited to one thread as
the CLI runs it. On a shared machine the wall clock measures the load, and even CPU time
drifts with it, so the scenarios are interleaved run by run (repeat r, seed s, every scenario)
and only figures from the same invocation are compared.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable

import numpy as np

from ..config import load_config
from ..sim.simulator import simulate, single_threaded_blas

COLUMNS = ("scenario", "algorithm", "runs", "simulated (s)", "CPU (s)", "wall (s)",
           "x real time (CPU)", "x real time (wall)", "per run x (CPU) min / median / max")


def timed_landing(config, algorithm: str | None, backend: str,
                  solver_dir: str | None) -> dict:
    """One landing: simulated, CPU and wall seconds of the whole simulate() call."""
    cpu, wall = time.process_time(), time.perf_counter()
    with single_threaded_blas():
        summary = simulate(config, algorithm, backend, solver_dir).summary
    return {"simulated_s": summary.simulated_s, "cpu_s": time.process_time() - cpu,
            "wall_s": time.perf_counter() - wall, "algorithm": summary.algorithm}


def speed_runs(scenarios: Iterable[str], algorithm: str | None, backend: str, seeds: int,
               repeats: int, solver_dir: str | None = None,
               progress: Callable = lambda: None) -> dict[str, list[dict]]:
    """scenario ──► its timed landings, interleaved: repeat, seed, then every scenario."""
    configs = {path: load_config(path) for path in scenarios}
    runs: dict[str, list[dict]] = {path: [] for path in configs}
    for _ in range(repeats):
        for seed in range(seeds):
            for path, config in configs.items():
                runs[path].append(timed_landing(config.with_overrides({"seed": seed}),
                                                algorithm, backend, solver_dir))
                progress()
    return runs


def speed_row(scenario: str, runs: list[dict]) -> dict:
    simulated = sum(r["simulated_s"] for r in runs)
    cpu, wall = sum(r["cpu_s"] for r in runs), sum(r["wall_s"] for r in runs)
    per_run = [r["simulated_s"] / r["cpu_s"] for r in runs]
    return {"scenario": scenario.rsplit("/", 1)[-1].removesuffix(".yaml"),
            "algorithm": runs[0]["algorithm"], "runs": len(runs), "simulated_s": simulated,
            "cpu_s": cpu, "wall_s": wall, "cpu_realtime_factor": simulated / cpu,
            "wall_realtime_factor": simulated / wall,
            "per_run": (min(per_run), float(np.median(per_run)), max(per_run))}


def speed_rows(runs: dict[str, list[dict]]) -> list[dict]:
    return [speed_row(scenario, scenario_runs) for scenario, scenario_runs in runs.items()]


def format_markdown(rows: list[dict]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for r in rows:
        cells = [r["scenario"], r["algorithm"], str(r["runs"]), f"{r['simulated_s']:.1f}",
                 f"{r['cpu_s']:.3f}", f"{r['wall_s']:.3f}", f"{r['cpu_realtime_factor']:.1f}",
                 f"{r['wall_realtime_factor']:.1f}",
                 " / ".join(f"{x:.1f}" for x in r["per_run"])]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
