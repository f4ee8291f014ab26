"""The ``python`` backend: OSQP through its Python interface, set up once per problem."""

from __future__ import annotations

import time

import numpy as np
import osqp

from ..config import SolverParams
from ..qp import ParametricQP
from .base import SolveResult, make_result
from .warm_start import shift_iterate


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
        self._px = qp.P.data.copy()
        self._iterate = None

    def solve(self, theta) -> SolveResult:
        start = time.perf_counter()
        data = self.qp.evaluate(theta)
        update = {"q": data.q, "l": data.l, "u": data.u}
        # A new P refactorizes the KKT matrix: skip it when b̄ (hence P) did not change.
        if data.Px is not None and not (data.Px == self._px).all():
            self._px[:] = data.Px
            update["Px"] = data.Px
        self._osqp.update(**update)
        result = self._osqp.solve(raise_error=False)
        info = result.info
        solved = make_result(result.x, info.status_val, info.iter, time.perf_counter() - start)
        if solved.ok:
            self._iterate = (result.x, result.y)
        elif self._iterate is not None and self.settings.warm_start:
            # A failed iterate is no warm start: the next solve begins at the last good one.
            self._osqp.warm_start(x=self._iterate[0], y=self._iterate[1])
        return solved

    def shift_warm_start(self, steps: int) -> None:
        """Warm-start the next solve from the last iterate moved ``steps`` stages ahead."""
        if self._iterate is None or not self.settings.warm_start:
            return
        x, y = shift_iterate(self.qp, *self._iterate, steps)
        if np.all(np.isfinite(x)) and np.all(np.isfinite(y)):
            self._osqp.warm_start(x=x, y=y)
