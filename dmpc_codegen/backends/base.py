"""What every solver backend returns: the project's own status enum and a result record."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np


class SolveStatus(enum.Enum):
    """Outcome of one QP solve. Only SOLVED and SOLVED_INACCURATE carry a solution."""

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


# OSQP's integer status values (osqp.SolverStatus, identical in the generated C) ──► ours.
_OSQP_STATUS = {
    1: SolveStatus.SOLVED,
    2: SolveStatus.SOLVED_INACCURATE,
    3: SolveStatus.PRIMAL_INFEASIBLE,
    4: SolveStatus.PRIMAL_INFEASIBLE,
    5: SolveStatus.DUAL_INFEASIBLE,
    6: SolveStatus.DUAL_INFEASIBLE,
    7: SolveStatus.MAX_ITER,
    8: SolveStatus.TIME_LIMIT,
}


def status_from_osqp(value: int) -> SolveStatus:
    """Map an OSQP status value; anything unknown (non-convex, interrupted, unsolved) fails."""
    return _OSQP_STATUS.get(int(value), SolveStatus.FAILED)


@dataclass
class SolveResult:
    """One solve: ``z`` is the primal solution, or None when the status is not usable."""

    z: np.ndarray | None
    status: SolveStatus
    iterations: int
    solve_time_s: float
    """Wall time of the whole call: θ ──► QP data update and the OSQP solve."""
    detail: str = ""
    """Why a solve failed before the solver ran (e.g. rejected QP data), else empty."""

    @property
    def ok(self) -> bool:
        return self.z is not None


OSQP_SIGINT = 10
"""osqp.SolverStatus.OSQP_SIGINT: OSQP's own SIGINT handler caught a Ctrl-C during the solve."""


def make_result(x: np.ndarray, status_value: int, iterations: int, seconds: float) -> SolveResult:
    """A SolveResult that withholds the iterate of every unusable or non-finite solve.

    A Ctrl-C that OSQP caught is not a failed solve: it is handed back as KeyboardInterrupt.
    """
    if int(status_value) == OSQP_SIGINT:
        raise KeyboardInterrupt("Ctrl-C during an OSQP solve")
    status = status_from_osqp(status_value)
    if status.usable and not np.all(np.isfinite(x)):
        status = SolveStatus.FAILED
    z = np.array(x, dtype=float, copy=True) if status.usable else None
    return SolveResult(z, status, int(iterations), seconds)


def failed_result(detail: str, seconds: float) -> SolveResult:
    """The result of a solve refused before the solver ran (invalid QP data, ...)."""
    return SolveResult(None, SolveStatus.FAILED, 0, seconds, detail)
