"""Solver backends by name: ``python`` (interpreted OSQP) and ``compiled`` (generated C)."""

from __future__ import annotations

from ..config import SolverParams
from ..errors import SolverError
from ..qp import ParametricQP
from .base import SolveResult, SolveStatus
from .interpreted import InterpretedSolver

BACKENDS = ("python", "compiled")


def make_solver(backend: str, qp: ParametricQP, settings: SolverParams | None = None, **options):
    """A solver for ``qp``: ``solve(theta) -> SolveResult``, the same for every backend."""
    if backend == "python":
        return InterpretedSolver(qp, settings)
    if backend == "compiled":
        from .compiled import CompiledSolver  # noqa: PLC0415 (needs the generated code)
        return CompiledSolver(qp, settings, **options)
    raise SolverError(f"backend: unknown name {backend!r}; valid names are: {', '.join(BACKENDS)}")


__all__ = ["BACKENDS", "InterpretedSolver", "SolveResult", "SolveStatus", "make_solver"]
