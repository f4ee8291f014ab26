"""Per-problem QP size, build time and solve time over horizons: the linear-growth table."""

from __future__ import annotations

import time
from typing import Callable, Iterable

import numpy as np

from ..backends import make_solver
from ..config import Config
from ..problems import build_problem
from ..qp import ParametricQP


def perturbed_thetas(qp: ParametricQP, count: int, seed: int = 0) -> list[np.ndarray]:
    """θ draws near the nominal one (b̄ kept binary), so warm starts are realistic."""
    rng = np.random.default_rng(seed)
    nominal = qp.nominal_theta()
    fixed = np.zeros(nominal.size, dtype=bool)
    if "b" in qp.theta_layout.names:
        field = qp.theta_layout["b"]
        fixed[field.offset:field.offset + field.size] = True
    return [np.where(fixed, nominal, nominal + rng.normal(0, 0.05, nominal.size))
            for _ in range(count)]


def measure(name: str, config: Config, horizon: int, backend: str = "python",
            solves: int = 30) -> dict:
    start = time.perf_counter()
    qp = build_problem(name, config, horizon)
    build_s = time.perf_counter() - start
    solver = make_solver(backend, qp, config.solver)
    times = [solver.solve(theta).solve_time_s for theta in perturbed_thetas(qp, solves)]
    dims = qp.dimensions()
    return {"problem": name, "N": horizon, "variables": dims["n"], "constraints": dims["m"],
            "nnz": dims["nnz_P"] + dims["nnz_A"], "build_ms": build_s * 1e3,
            "median_solve_ms": float(np.median(times[5:])) * 1e3}


def scaling_table(names: Iterable[str], horizons: Iterable[int], config: Config,
                  backend: str = "python", progress: Callable = lambda row: None) -> list[dict]:
    rows = []
    for name in names:
        for horizon in horizons:
            rows.append(measure(name, config, horizon, backend))
            progress(rows[-1])
    return rows


def format_markdown(rows: list[dict]) -> str:
    lines = ["| problem | N | variables | constraints | nnz(P)+nnz(A) | build (ms) | median solve (ms) |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['problem']} | {r['N']} | {r['variables']} | {r['constraints']} | "
                     f"{r['nnz']} | {r['build_ms']:.1f} | {r['median_solve_ms']:.2f} |")
    return "\n".join(lines)
