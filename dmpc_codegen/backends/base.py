"""The solver contract: the project's status enum, the result record and the Solver Protocol."""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable
from collections.abc import Callable

import numpy as np

if TYPE_CHECKING:
    from ..qp import ParametricQP


class SolveStatus(enum.Enum):
    """Outcome of one QP solve, whatever the library. Only SOLVED and SOLVED_INACCURATE carry
    a solution. Each library has one mapping onto it (``osqp_status``, ``piqp_status``)."""

    SOLVED = "solved"
    SOLVED_INACCURATE = "solved_inaccurate"
    PRIMAL_INFEASIBLE = "primal_infeasible"
    DUAL_INFEASIBLE = "dual_infeasible"
    MAX_ITER = "max_iter"
    TIME_LIMIT = "time_limit"
    FAILED = "failed"

    @property
    def usable(self) -> bool:
        return self in (SolveStatus.SOLVED, SolveStatus.SOLVED_INACCURATE)


@dataclass
class SolveResult:
    """One solve: ``z`` is the primal solution, or None when the status is not usable."""

    z: np.ndarray | None
    status: SolveStatus
    iterations: int
    solve_time_s: float
    """Wall time of the whole call: θ ──► QP data update and the solve."""
    detail: str = ""
    """Why a solve failed before the solver ran (e.g. rejected QP data), else empty."""
    objective: float | None = None
    """½ zᵀ P z + qᵀ z at ``z`` as the library reports it (None when not usable)."""

    @property
    def ok(self) -> bool:
        return self.z is not None


def make_result(x: np.ndarray | None, status: SolveStatus, iterations: int, seconds: float,
                objective: float | None = None) -> SolveResult:
    """A SolveResult that withholds the iterate of every unusable or non-finite solve."""
    if status.usable and (x is None or not np.isfinite(x).all()):
        status = SolveStatus.FAILED
    if not status.usable:
        return SolveResult(None, status, int(iterations), seconds)
    return SolveResult(np.array(x, dtype=float, copy=True), status, int(iterations), seconds,
                       objective=None if objective is None else float(objective))


def failed_result(detail: str, seconds: float) -> SolveResult:
    """The result of a solve refused before the solver ran (invalid QP data, ...)."""
    return SolveResult(None, SolveStatus.FAILED, 0, seconds, detail)


@runtime_checkable
class Solver(Protocol):
    """A solver of one ParametricQP, constructed ready to solve (set up at the nominal θ).

    - ``solve(θ)`` evaluates the QP data at θ, refuses invalid data (backends/validation.py)
      and solves; only a usable status carries ``z``. A failed solve is never a solution.
    - Warm start (``settings.warm_start``, where the library has one): each solve starts
      from the previous solution; after a failed solve, from the last good one.
    - ``shift_warm_start(n)``: the next solve starts from the last good solution moved n
      stages along the horizon (``settings.shift_warm_start``); a no-op where the library has
      no warm start. The Planner calls it with the steps elapsed since its previous solve.
    """

    backend: str
    qp: ParametricQP

    def solve(self, theta: np.ndarray) -> SolveResult: ...

    def shift_warm_start(self, steps: int) -> None: ...


SolverFactory = Callable[[str, int], Solver]
"""(problem name, horizon N) ──► a new Solver: what the agents are given."""
