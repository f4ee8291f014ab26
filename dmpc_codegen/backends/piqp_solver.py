"""The ``piqp`` backend: PIQP (proximal interior point) through its Python interface.

PIQP's form is  min ½ zᵀPz + cᵀz  s.t.  A z = b,  h_l ≤ G z ≤ h_u : the rows the ParametricQP
declares as equalities (x₀ and the dynamics) become A z = b, the stage rows G z, with bounds
at ±INFINITY passed as ±inf. P is the same upper triangle the OSQP backends use. The KKT
systems are factored by PIQP's ``sparse_multistage`` backend, which exploits the stage-wise
(block-tridiagonal) structure of the horizon. An interior point method has no warm start,
so ``shift_warm_start`` is a no-op and each solve starts afresh.

Settings: ``solver.eps_abs`` / ``eps_rel`` are PIQP's tolerances too, ``duality_gap_eps``
its duality-gap tolerances (null: PIQP's 1e-8 / 1e-9), ``piqp_kkt_solver`` the KKT
factorization (null: sparse_multistage); ``max_iter`` is not
mapped (OSQP counts ADMM iterations, thousands; PIQP's default of 250 interior point
iterations is kept), nor are ρ and polishing, which PIQP does not have.
"""

from __future__ import annotations

import time

import numpy as np
import piqp

from ..config import SolverParams
from ..qp import INFINITY, ParametricQP
from .base import SolveResult, SolveStatus, failed_result, make_result
from .validation import evaluate_checked

KKT_SOLVER = "sparse_multistage"
"""PIQP's KKT backend for the horizon's stage structure (in the wheel since PIQP 0.5)."""

PIQP_STATUS = {
    piqp.Status.PIQP_SOLVED: SolveStatus.SOLVED,
    piqp.Status.PIQP_MAX_ITER_REACHED: SolveStatus.MAX_ITER,
    piqp.Status.PIQP_PRIMAL_INFEASIBLE: SolveStatus.PRIMAL_INFEASIBLE,
    piqp.Status.PIQP_DUAL_INFEASIBLE: SolveStatus.DUAL_INFEASIBLE,
}
"""PIQP's status ──► SolveStatus; numerical trouble, unsolved and invalid settings fail."""


def piqp_status(status) -> SolveStatus:
    return PIQP_STATUS.get(status, SolveStatus.FAILED)


def _infinite(bounds: np.ndarray) -> np.ndarray:
    """OSQP-style bounds (±INFINITY: absent) as PIQP's (±inf)."""
    return np.where(bounds >= INFINITY, np.inf, np.where(bounds <= -INFINITY, -np.inf, bounds))


class PIQPSolver:
    """Solves a ParametricQP at θ with PIQP (no warm start: see the module docstring)."""

    backend = "piqp"

    def __init__(self, qp: ParametricQP, settings: SolverParams | None = None,
                 kkt_solver: str | None = None):
        self.qp = qp
        self.settings = settings or SolverParams()
        self._eq = qp.equality_rows
        rows = qp.A.tocsr()
        equalities, inequalities = rows[self._eq].tocsc(), rows[self._eq.stop:].tocsc()
        data = qp.evaluate(qp.nominal_theta())
        self._P = qp.P.copy()
        self._solver = piqp.SparseSolver()
        options = self._solver.settings
        options.kkt_solver = getattr(piqp.KKTSolver, kkt_solver or self.settings.piqp_kkt_solver
                                     or KKT_SOLVER)
        options.eps_abs, options.eps_rel = self.settings.eps_abs, self.settings.eps_rel
        options.verbose = False
        if self.settings.duality_gap_eps is not None:
            # PIQP stops on the duality gap too, at 1e-8 / 1e-9 by default: with the residuals
            # at eps = 1e-3 that gap alone asked for ~60 % more iterations (problem (2)).
            options.eps_duality_gap_abs = options.eps_duality_gap_rel = \
                self.settings.duality_gap_eps
        self._solver.setup(self._P, data.q.copy(), equalities, data.l[self._eq].copy(),
                           inequalities, *self._inequality_bounds(data.l, data.u))

    def _inequality_bounds(self, l: np.ndarray, u: np.ndarray):
        stage = slice(self._eq.stop, None)
        return _infinite(l[stage]), _infinite(u[stage])

    def solve(self, theta) -> SolveResult:
        start = time.perf_counter()
        data, reason = evaluate_checked(self.qp, theta)
        if reason is not None:
            return failed_result(f"{self.qp.name}: {reason}", time.perf_counter() - start)
        h_l, h_u = self._inequality_bounds(data.l, data.u)
        update = {"c": data.q, "b": data.l[self._eq], "h_l": h_l, "h_u": h_u}
        # A new P refactorizes the KKT matrix: skip it when b̄ (hence P) did not change.
        if data.Px is not None and not (data.Px == self._P.data).all():
            self._P.data[:] = data.Px
            update["P"] = self._P
        self._solver.update(**update)
        status = self._solver.solve()
        result, info = self._solver.result, self._solver.result.info
        return make_result(result.x, piqp_status(status), info.iter,
                           time.perf_counter() - start, info.primal_obj)

    def dual(self) -> np.ndarray | None:
        """The last solve's multipliers in OSQP's form, one per row of ``qp.A``: the
        equalities' y, then z_u − z_l of the stage rows (None before a solve)."""
        result = self._solver.result
        if result is None or result.y is None:
            return None
        return np.concatenate([result.y, result.z_u - result.z_l])

    def shift_warm_start(self, steps: int) -> None:
        """No-op: PIQP's interior point method starts every solve afresh."""
