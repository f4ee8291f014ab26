"""Compiled (generated C) vs interpreted OSQP, solving the same θ sequence side by side.

``dmpc-codegen bench codegen`` generates (or reuses, when up to date) each requested solver,
then solves one sequence of θ (perturbed around the nominal one, warm-started) with both
backends.  Solve time is the backends' ``solve_time_s``: θ ──► QP data ──► OSQP solve.
"""

from __future__ import annotations

from pathlib import Path
from collections.abc import Callable

import numpy as np

from ..backends import problem_solver
from ..config import Config
from ..problems import build_problem
from .qp_scaling import perturbed_thetas

BACKENDS = ("python", "compiled")
WARMUP = 5  # solves left out of the medians (first solves after set-up)


def compare_backends(name: str, horizon: int, config: Config, solver_dir: Path,
                     solves: int) -> dict:
    """Median solve time per backend, median iterations and the largest |z_py − z_c|."""
    qp = build_problem(name, config, horizon)
    solvers = {"python": problem_solver("python", qp, config),
               "compiled": problem_solver("compiled", qp, config, generated_dir=solver_dir)}
    times: dict[str, list[float]] = {b: [] for b in BACKENDS}
    iterations, diff = [], 0.0
    for theta in perturbed_thetas(qp, solves):
        results = {b: solvers[b].solve(theta) for b in BACKENDS}
        for backend, result in results.items():
            times[backend].append(result.solve_time_s)
        iterations.append(results["compiled"].iterations)
        if results["python"].ok and results["compiled"].ok:
            diff = max(diff, float(np.abs(results["python"].z - results["compiled"].z).max()))
    median = {b: float(np.median(t[WARMUP:] or t)) * 1e3 for b, t in times.items()}
    return {"problem": name, "N": horizon, "python_ms": median["python"],
            "compiled_ms": median["compiled"], "ratio": median["compiled"] / median["python"],
            "iterations": float(np.median(iterations)), "max_diff": diff}


def comparison_rows(names: list[str], horizons: list[int], config: Config, solver_dir: Path,
                    solves: int, progress: Callable[[dict], None] = lambda row: None
                    ) -> list[dict]:
    rows = []
    for horizon in horizons:
        for name in names:
            rows.append(compare_backends(name, horizon, config, solver_dir, solves))
            progress(rows[-1])
    return rows


def format_markdown(rows: list[dict]) -> str:
    lines = ["| problem | N | interpreted median (ms) | compiled median (ms) | ratio | "
             "iterations (median) | max abs diff z |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['problem']} | {r['N']} | {r['python_ms']:.3f} | "
                     f"{r['compiled_ms']:.3f} | {r['ratio']:.2f} | {r['iterations']:.0f} | "
                     f"{r['max_diff']:.1e} |")
    return "\n".join(lines)
