"""An iteration budget with a fallback: ``solver.problems.<name>.fallback: piqp``.

The problem's own solver (OSQP, interpreted or generated) runs with its ``max_iter``; when it
stops without a usable solution (MAX_ITER or any other failure but refused data), the same
θ is solved by PIQP, whose interior point method needs 6–20 iterations whatever the warm
start — what bounds a step's solve time where ADMM has a tail of thousands of iterations
(problem (2) in waves: exact-penalty multipliers of ~1000 moving between rows). The OSQP
failure is never applied; the fallback's solution is, and the primary solver is warm-started
from it (primal and dual: OSQP's y is PIQP's [y; z_u − z_l]), so that the next solve
starts at the optimum of this one instead of at the last good iterate.

A solve's time and iterations are the sum of both solvers' (what the step spent).
"""

from __future__ import annotations

import time

import numpy as np

from .base import SolveResult, Solver
from .piqp_solver import PIQPSolver

class FallbackSolver:
    """``primary``, and ``fallback`` on the θ where ``primary`` fails (see the module docstring)."""

    def __init__(self, primary: Solver, fallback: PIQPSolver):
        self.primary = primary
        self.fallback = fallback
        self.qp = primary.qp
        self.backend = primary.backend
        self.settings = primary.settings
        self.fallbacks = 0
        """Solves the fallback answered (read by benchmarks)."""

    def solve(self, theta) -> SolveResult:
        start = time.perf_counter()
        first = self.primary.solve(theta)
        if first.ok or first.detail:  # refused data (a detail) would be refused again
            return first
        second = self.fallback.solve(theta)
        self.fallbacks += second.ok
        second.iterations += first.iterations
        second.solve_time_s = time.perf_counter() - start
        if second.ok:
            self._warm_start_primary(second.z)
        return second

    def _warm_start_primary(self, z: np.ndarray) -> None:
        dual = self.fallback.dual()
        warm = getattr(self.primary, "warm_start", None)
        if warm is not None and dual is not None and np.all(np.isfinite(dual)):
            warm(z, dual)

    def shift_warm_start(self, steps: int) -> None:
        self.primary.shift_warm_start(steps)


def fallback_solver(primary: Solver) -> Solver:
    """``primary`` wrapped with its PIQP fallback (with the problem's settings, primary's)."""
    return FallbackSolver(primary, PIQPSolver(primary.qp, primary.settings))


__all__ = ["FallbackSolver", "fallback_solver"]
