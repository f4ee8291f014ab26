"""Per-problem QP size and solve time over horizons, on several solver libraries side by side.

For each problem and N the same θ draws are solved by every backend (default: OSQP through
its Python interface and PIQP): median solve time, median iterations, and how far each
backend's objective is from the first one's, ½zᵀPz + qᵀz evaluated here at each solution
(relative to max(1, |objective|)). Linear growth in N shows in the time columns.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from collections.abc import Callable, Iterable

import numpy as np

from ..backends import problem_solver
from ..config import Config
from ..problems import build_problem
from ..qp import ParametricQP

SOLVES = 30
WARMUP = 5
"""Solves per (problem, N, backend); the first WARMUP are not timed (warm start settles)."""


def perturbed_thetas(qp: ParametricQP, count: int, seed: int = 0) -> list[np.ndarray]:
    """θ draws near the nominal one (b̄ kept binary), so warm starts are realistic."""
    rng = np.random.default_rng(seed)
    nominal = qp.nominal_theta()
    fixed = np.zeros(nominal.size, dtype=bool)
    if "b" in qp.theta_layout.names:
        field_b = qp.theta_layout["b"]
        fixed[field_b.offset:field_b.offset + field_b.size] = True
    return [np.where(fixed, nominal, nominal + rng.normal(0, 0.05, nominal.size))
            for _ in range(count)]


def objective(qp: ParametricQP, theta: np.ndarray, z: np.ndarray) -> float:
    """½ zᵀ P z + q(θ)ᵀ z with P's full symmetric form from its stored upper triangle."""
    data = qp.evaluate(theta)
    P = qp.P.copy()
    if data.Px is not None:
        P.data[:] = data.Px
    Pz = P @ z + P.T @ z - P.diagonal() * z
    return float(0.5 * z @ Pz + data.q @ z)


@dataclass
class BackendRun:
    """One backend on one (problem, N): per-θ objectives (NaN where the solve failed)."""

    backend: str
    solve_ms: list[float] = field(default_factory=list)
    iterations: list[int] = field(default_factory=list)
    objectives: list[float] = field(default_factory=list)
    failures: int = 0


def run_backend(backend: str, qp: ParametricQP, config: Config, thetas, **options) -> BackendRun:
    solver = problem_solver(backend, qp, config, **options)
    run = BackendRun(backend)
    for theta in thetas:
        result = solver.solve(theta)
        run.solve_ms.append(result.solve_time_s * 1e3)
        run.iterations.append(result.iterations)
        run.objectives.append(objective(qp, theta, result.z) if result.ok else float("nan"))
        run.failures += not result.ok
    return run


def _relative_gap(objectives: list[float], reference: list[float]) -> float:
    a, b = np.asarray(objectives), np.asarray(reference)
    gaps = np.abs(a - b) / np.maximum(1.0, np.abs(b))
    return float(np.max(gaps)) if gaps.size else float("nan")


def measure(name: str, config: Config, horizon: int, backends: tuple[str, ...] = ("python",),
            solves: int = SOLVES, **options) -> dict:
    """One table row: the QP's size and build time, then each backend's numbers."""
    start = time.perf_counter()
    qp = build_problem(name, config, horizon)
    build_s = time.perf_counter() - start
    thetas = perturbed_thetas(qp, solves)
    runs = [run_backend(b, qp, config, thetas, **options.get(b, {})) for b in backends]
    dims = qp.dimensions()
    timed = slice(min(WARMUP, solves - 1), None)
    return {"problem": name, "N": horizon, "variables": dims["n"], "constraints": dims["m"],
            "nnz": dims["nnz_P"] + dims["nnz_A"], "build_ms": build_s * 1e3,
            "backends": {r.backend: {
                "median_solve_ms": float(np.median(r.solve_ms[timed])),
                "median_iterations": float(np.median(r.iterations[timed])),
                "failures": r.failures,
                "objective_gap": _relative_gap(r.objectives, runs[0].objectives)}
                for r in runs}}


def scaling_table(names: Iterable[str], horizons: Iterable[int], config: Config,
                  backends: tuple[str, ...] = ("python",), progress: Callable = lambda row: None,
                  solves: int = SOLVES, **options) -> list[dict]:
    rows = []
    for name in names:
        for horizon in horizons:
            rows.append(measure(name, config, horizon, backends, solves, **options))
            progress(rows[-1])
    return rows


def format_markdown(rows: list[dict]) -> str:
    backends = list(rows[0]["backends"]) if rows else []
    first = backends[0] if backends else ""
    head = ["problem", "N", "variables", "constraints", "nnz(P)+nnz(A)", "build (ms)"]
    for b in backends:
        head += [f"{b} solve (ms)", f"{b} iterations"]
        if b != first:
            head += [f"{b} / {first} time", f"{b} objective gap"]
    lines = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 1)]
    for r in rows:
        cells = [r["problem"], str(r["N"]), str(r["variables"]), str(r["constraints"]),
                 str(r["nnz"]), f"{r['build_ms']:.1f}"]
        for b in backends:
            s = r["backends"][b]
            failed = f" ({s['failures']} failed)" if s["failures"] else ""
            cells += [f"{s['median_solve_ms']:.2f}{failed}", f"{s['median_iterations']:.0f}"]
            if b != first:
                ratio = s["median_solve_ms"] / r["backends"][first]["median_solve_ms"]
                cells += [f"{ratio:.2f}", f"{s['objective_gap']:.1e}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
