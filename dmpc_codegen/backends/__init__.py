"""Solver backends by name: ``python`` (interpreted OSQP) and ``compiled`` (generated C)."""

from __future__ import annotations

from ..config import SolverParams
from ..errors import SolverError
from ..qp import ParametricQP
from .base import SolveResult, SolveStatus
from .interpreted import InterpretedSolver
from .warm_start import ShiftedWarmStart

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


def solver_factory(backend: str, config, solver_dir=None):
    """(problem name, N) ──► a new solver of ``backend``: what the agents are given.

    ``solver_dir`` is where the compiled backend finds ``<problem>_N<N>/`` folders.
    """
    from ..problems import build_problem  # noqa: PLC0415 (problems import the backends' users)

    if backend not in BACKENDS:
        raise SolverError(f"backend: unknown name {backend!r}; valid names are: "
                          f"{', '.join(BACKENDS)}")
    options = {} if backend == "python" else {"generated_dir": solver_dir or "generated"}

    def make(name: str, horizon: int):
        solver = make_solver(backend, build_problem(name, config, horizon), config.solver,
                             **options)
        if config.solver.shift_warm_start and config.solver.warm_start:
            solver = ShiftedWarmStart(solver)
        return solver

    return make
