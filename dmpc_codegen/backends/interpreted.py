"""The ``python`` backend: OSQP through its Python interface, set up once per problem."""

from __future__ import annotations

import time

import numpy as np
import osqp

from ..config import SolverParams
from ..errors import SolverError
from ..qp import ParametricQP, QPData
from .base import SolveResult, failed_result, make_result
from .osqp_status import osqp_status
from .validation import invalid_data
from .warm_start import shift_iterate, shifting


class InterpretedSolver:
    """Solves a ParametricQP at θ, warm-started from the previous solution."""

    backend = "python"

    def __init__(self, qp: ParametricQP, settings: SolverParams | None = None):
        self.qp = qp
        self.settings = settings or SolverParams()
        data = qp.evaluate(qp.nominal_theta())
        self._osqp = osqp.OSQP()
        self._osqp.setup(qp.P, data.q.copy(), qp.A, data.l.copy(), data.u.copy(),
                         verbose=False, **self.settings.osqp_settings())
        # osqp.OSQP.update drops the update's exit flag (a rejected update only prints an
        # error, then the old data are solved): the binding below returns it.
        self._native = getattr(self._osqp, "_solver", None)
        if not hasattr(self._native, "update_data_vec"):
            raise SolverError(f"osqp {osqp.__version__}: no update_data_vec to check updates")
        self._px = qp.P.data.copy()
        self._iterate = None

    def _load(self, data: QPData) -> str | None:
        """Load the data at one θ into OSQP; why they were refused, or None."""
        reason = invalid_data(data, self.qp)
        if reason is not None:
            return reason
        if self._native.update_data_vec(q=data.q, l=data.l, u=data.u) != 0:
            return "OSQP rejected the update of q, l, u"
        # A new P refactorizes the KKT matrix: skip it when b̄ (hence P) did not change.
        if data.Px is not None and not (data.Px == self._px).all():
            self._px[:] = np.nan  # until the update succeeds, no P is known to be loaded
            if self._native.update_data_mat(P_x=data.Px, P_i=None, A_x=None, A_i=None) != 0:
                return "OSQP rejected the update of P (not convex?)"
            self._px[:] = data.Px
        return None

    def solve(self, theta) -> SolveResult:
        start = time.perf_counter()
        reason = self._load(self.qp.evaluate(theta))
        if reason is not None:
            return failed_result(f"{self.qp.name}: {reason}", time.perf_counter() - start)
        # The binding directly: osqp.OSQP.solve also copies every info field into a namespace
        # per call (3–4 % of a python-backend landing, profiled), which nothing here reads.
        self._native.solve()
        info, solution = self._native.info, self._native.solution
        x = solution.x  # the binding returns a fresh copy on every access
        solved = make_result(x, osqp_status(info.status_val), info.iter,
                             time.perf_counter() - start, info.obj_val)
        if solved.ok:
            self._iterate = (x, solution.y)
        elif self._iterate is not None and self.settings.warm_start:
            # A failed iterate is no warm start: the next solve begins at the last good one.
            self._osqp.warm_start(x=self._iterate[0], y=self._iterate[1])
        return solved

    def warm_start(self, x: np.ndarray, y: np.ndarray) -> None:
        """Start the next solve (and later shifts) from the primal-dual pair (x, y)."""
        self._iterate = (np.array(x, dtype=float), np.array(y, dtype=float))
        if self.settings.warm_start:
            self._osqp.warm_start(x=self._iterate[0], y=self._iterate[1])

    def shift_warm_start(self, steps: int) -> None:
        """Warm-start the next solve from the last iterate moved ``steps`` stages ahead."""
        if self._iterate is None or steps <= 0 or not shifting(self.settings):
            return
        x, y = shift_iterate(self.qp, *self._iterate, steps)
        if np.isfinite(x).all() and np.isfinite(y).all():
            self._osqp.warm_start(x=x, y=y)
