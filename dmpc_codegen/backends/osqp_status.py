"""OSQP's status values ──► SolveStatus (the Python interface and the generated C use both
osqp's own constants, ``osqp.SolverStatus``; the generated solver.h copies them)."""

from __future__ import annotations

import osqp

from .base import SolveStatus

_BY_NAME = {
    "OSQP_SOLVED": SolveStatus.SOLVED,
    "OSQP_SOLVED_INACCURATE": SolveStatus.SOLVED_INACCURATE,
    "OSQP_PRIMAL_INFEASIBLE": SolveStatus.PRIMAL_INFEASIBLE,
    "OSQP_PRIMAL_INFEASIBLE_INACCURATE": SolveStatus.PRIMAL_INFEASIBLE,
    "OSQP_DUAL_INFEASIBLE": SolveStatus.DUAL_INFEASIBLE,
    "OSQP_DUAL_INFEASIBLE_INACCURATE": SolveStatus.DUAL_INFEASIBLE,
    "OSQP_MAX_ITER_REACHED": SolveStatus.MAX_ITER,
    "OSQP_TIME_LIMIT_REACHED": SolveStatus.TIME_LIMIT,
}
OSQP_STATUS = {int(osqp.SolverStatus[name]): status for name, status in _BY_NAME.items()}
"""Every other value (non-convex, unsolved) is a failure; interrupted raises (below)."""


OSQP_SIGINT = int(osqp.SolverStatus.OSQP_SIGINT)
"""OSQP's own SIGINT handler caught a Ctrl-C during the solve."""


def osqp_status(value: int) -> SolveStatus:
    """Map an OSQP status value; anything unknown (non-convex, unsolved) fails.

    A Ctrl-C that OSQP caught is not a failed solve: it is handed back as KeyboardInterrupt.
    """
    if int(value) == OSQP_SIGINT:
        raise KeyboardInterrupt("Ctrl-C during an OSQP solve")
    return OSQP_STATUS.get(int(value), SolveStatus.FAILED)
