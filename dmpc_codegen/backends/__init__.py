"""Solver backends by name: every one implements the :class:`Solver` Protocol.

``python``: OSQP through its Python interface; ``compiled``: the generated embedded C solver
(``dmpc-codegen generate``); ``piqp``: PIQP through its Python interface. The registry below
is the one list of names (the CLI's ``--backend`` choices come from it).
"""

from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Callable

from ..config import SolverParams
from ..errors import SolverError
from ..problems import build_problem
from ..qp import ParametricQP
from .base import Solver, SolverFactory, SolveResult, SolveStatus
from .interpreted import InterpretedSolver
from .piqp_solver import PIQPSolver


def _compiled(qp: ParametricQP, settings: SolverParams | None, **options) -> Solver:
    # The compiled backend needs the codegen stack (templates, CMake): loaded when chosen.
    from .compiled import CompiledSolver
    return CompiledSolver(qp, settings, **options)


@dataclass(frozen=True)
class Backend:
    """One registered backend: ``make(qp, settings, **options)`` ──► a Solver."""

    name: str
    description: str
    make: Callable[..., Solver]
    generated: bool = False
    """Loads solvers generated beforehand (``generated_dir`` option: where they are)."""


REGISTRY: dict[str, Backend] = {b.name: b for b in (
    Backend("python", "OSQP through its Python interface", InterpretedSolver),
    Backend("compiled", "the generated embedded C solver (OSQP), see `generate`", _compiled,
            generated=True),
    Backend("piqp", "PIQP (proximal interior point, sparse_multistage KKT) through its "
            "Python interface", PIQPSolver),
)}
BACKENDS = tuple(REGISTRY)
"""Every backend name, in the order the CLI lists them."""


def backend(name: str) -> Backend:
    if name not in REGISTRY:
        raise SolverError(f"backend: unknown name {name!r}; valid names are: "
                          f"{', '.join(BACKENDS)}")
    return REGISTRY[name]


def make_solver(name: str, qp: ParametricQP, settings: SolverParams | None = None,
                **options) -> Solver:
    """A solver for ``qp`` on backend ``name`` with exactly ``settings``: no config, so no
    ``solver.problems.<name>.fallback`` (a config's problem is :func:`problem_solver`'s)."""
    return backend(name).make(qp, settings, **options)


def problem_solver(name: str, qp: ParametricQP, config, **options) -> Solver:
    """The solver of ``config``'s problem ``qp.name`` on backend ``name``: the problem's
    settings (``config.solver.for_problem``) and, where ``solver.problems.<problem>.fallback``
    is set, its fallback (backends/fallback.py). Every solver made from a config is made
    here, so none can miss either."""
    solver = make_solver(name, qp, config.solver.for_problem(qp.name), **options)
    if config.solver.fallback_for(qp.name) is None or solver.backend == "piqp":
        return solver
    from .fallback import fallback_solver
    return fallback_solver(solver)


def solver_factory(name: str, config, solver_dir=None) -> SolverFactory:
    """(problem name, N) ──► a new solver of backend ``name``: what the agents are given.

    A problem whose ``solver.problems.<problem>.backend`` is set gets that backend, and
    every problem its own settings and fallback (:func:`problem_solver`). ``solver_dir`` is
    where a generated backend finds ``<problem>_N<N>/`` folders.
    """
    backend(name)

    def make(problem: str, horizon: int) -> Solver:
        chosen = backend(config.solver.backend_for(problem) or name)
        options = {"generated_dir": solver_dir or "generated"} if chosen.generated else {}
        return problem_solver(chosen.name, build_problem(problem, config, horizon), config,
                              **options)

    return make


__all__ = ["BACKENDS", "REGISTRY", "Backend", "InterpretedSolver", "PIQPSolver", "SolveResult",
           "SolveStatus",
           "Solver", "SolverFactory", "backend", "make_solver", "problem_solver", "solver_factory"]
