"""The paper's condensed formulation, kept only as the horizon benchmark's baseline.

The states are eliminated with the prediction matrices, x = Φ x0 + Λ u (x_k = A^k x0 +
Σ_{j<k} A^{k−1−j} B u_j), so the decision vector is v = [u_0…u_N, s_0…s_N] (inputs, then
slacks) and the QP is dense:

    minimize ½ vᵀ P_c v + q_c(θ)ᵀ v   subject to   l_c(θ) ≤ A_c v ≤ u_c(θ)

with P_c = Mᵀ P M, q_c = Mᵀ (P c + q), A_c = A_stage M and the bounds shifted by
A_stage c, where z = M v + c (c = Φ x0 in the state rows) and P, q, A_stage, l, u are the
sparse problem's own data: the costs and constraints are exactly the same, only the
formulation differs. Per solve this costs O(N²) dense products (q_c, the bounds, the
predicted states) and, when θ changes P (the vertical problem's gates b̄), an O(N³)
product Λᵀ P_xx Λ and a refactorization of OSQP's now dense KKT matrix.

:class:`CondensedSolver` offers the interface the agents use (``.qp`` with the sparse θ
layout, ``pack_theta`` and ``unpack``; ``solve(theta) -> SolveResult`` with the sparse z), so
the same agents run on it.
"""

from __future__ import annotations

import time

import numpy as np
import osqp
import scipy.sparse as sp

from ..backends.base import SolveResult, failed_result, make_result
from ..backends.osqp_status import osqp_status
from ..backends.validation import evaluate_checked
from ..config import Config, SolverParams
from ..problems import build_problem
from ..qp import INFINITY, ParametricQP


def prediction_matrices(A: np.ndarray, B: np.ndarray, N: int) -> tuple[np.ndarray, np.ndarray]:
    """Φ ((N+1)·n_x × n_x) and Λ ((N+1)·n_x × (N+1)·n_u), stage-major: x = Φ x0 + Λ u."""
    nx, nu = B.shape
    Phi = np.empty((N + 1, nx, nx))
    Phi[0] = np.eye(nx)
    for k in range(N):
        Phi[k + 1] = A @ Phi[k]
    Lam = np.zeros((N + 1, nx, N + 1, nu))
    for i in range(N):  # block (k, j) = A^i B with i = k − 1 − j
        j = np.arange(N - i)
        Lam[j + i + 1, :, j, :] = Phi[i] @ B
    return Phi.reshape((N + 1) * nx, nx), Lam.reshape((N + 1) * nx, (N + 1) * nu)


class CondensedQP:
    """The condensed form of a :class:`ParametricQP` (see the module docstring)."""

    def __init__(self, qp: ParametricQP):
        spec, N = qp.spec, qp.horizon
        self.qp = qp
        nx, nu, nw = spec.nx, spec.nu, spec.nw
        start = (np.arange(N + 1) * nw)[:, None]
        self.ix = (start + np.arange(nx)).ravel()
        self.iu = (start + nx + np.arange(nu)).ravel()
        self.i_s = (start + nx + nu + np.arange(spec.n_slack)).ravel()
        self.iv = np.concatenate([self.iu, self.i_s])
        self.nx, self.n_u, self.n_v = nx, self.iu.size, self.iv.size
        self.Phi, self.Lam = prediction_matrices(spec.A, spec.B, N)
        first_stage_row = (N + 1) * nx  # the initial-state and dynamics rows vanish
        A_stage = qp.A.tocsr()[first_stage_row:]
        self.A_x = A_stage[:, self.ix].tocsr()
        self.A = sp.hstack([sp.csc_matrix(self.A_x @ self.Lam) + A_stage[:, self.iu],
                            A_stage[:, self.i_s]]).tocsc()
        self.A.eliminate_zeros()
        self.first_stage_row = first_stage_row
        # Fixed P_c pattern: the structural nonzeros (no cancellation with |·| values).
        self._P_triu = qp.P.copy()
        pattern = sp.triu(sp.csc_matrix(self._dense_cost(self._full(np.abs(qp.P.data) + 1.0),
                                                         np.abs(self.Lam)))).tocsc()
        pattern.sort_indices()
        self._rows = pattern.indices
        self._cols = np.repeat(np.arange(self.n_v), np.diff(pattern.indptr))
        self.P = sp.csc_matrix((np.zeros(pattern.nnz), pattern.indices, pattern.indptr),
                               shape=pattern.shape)
        self.set_cost(qp.P.data)

    def _full(self, P_data: np.ndarray) -> sp.csr_matrix:
        """The symmetric sparse P for the values ``P_data`` of its upper triangle."""
        self._P_triu.data[:] = P_data
        return (self._P_triu + self._P_triu.T - sp.diags(self._P_triu.diagonal())).tocsr()

    def _dense_cost(self, P: sp.csr_matrix, Lam: np.ndarray) -> np.ndarray:
        """P_c = Mᵀ P M as a dense array."""
        ix, iu, i_s = self.ix, self.iu, self.i_s
        P_xx, P_ux, P_sx = P[ix][:, ix], P[iu][:, ix], P[i_s][:, ix]
        uu = Lam.T @ (P_xx @ Lam)
        cross = P_ux @ Lam
        uu += cross + cross.T + P[iu][:, iu]
        us = (P_sx @ Lam).T + P[iu][:, i_s]
        ss = P[i_s][:, i_s].toarray()
        return np.block([[uu, us], [us.T, ss]])

    def set_cost(self, P_data: np.ndarray) -> None:
        """Recompute P_c (and the blocks used by q_c) for new values of the sparse P."""
        P = self._full(P_data)
        self.P.data[:] = self._dense_cost(P, self.Lam)[self._rows, self._cols]
        self._P_vx = P[self.iv][:, self.ix].tocsr()
        self._P_xx = P[self.ix][:, self.ix].tocsr()

    def data(self, q: np.ndarray, l: np.ndarray, u: np.ndarray):
        """(q_c, l_c, u_c, c) from the sparse problem's q, l, u (x0 is in l's first rows)."""
        c = self.Phi @ l[:self.nx]
        q_c = q[self.iv] + self._P_vx @ c
        q_c[:self.n_u] += self.Lam.T @ (q[self.ix] + self._P_xx @ c)
        shift = self.A_x @ c
        l_s, u_s = l[self.first_stage_row:], u[self.first_stage_row:]
        l_c = np.where(l_s <= -INFINITY, l_s, l_s - shift)
        u_c = np.where(u_s >= INFINITY, u_s, u_s - shift)
        return q_c, l_c, u_c, c

    def expand(self, v: np.ndarray, c: np.ndarray) -> np.ndarray:
        """The sparse problem's z from the condensed solution v: states x = c + Λ u."""
        z = np.empty(self.qp.n)
        z[self.iv] = v
        z[self.ix] = c + self.Lam @ v[:self.n_u]
        return z


class CondensedSolver:
    """OSQP on the condensed QP, behind the sparse problem's interface (``.qp``, ``solve``)."""

    backend = "condensed"

    def __init__(self, qp: ParametricQP, settings: SolverParams | None = None):
        self.qp = qp
        self.settings = settings or SolverParams()
        self.condensed = CondensedQP(qp)
        data = qp.evaluate(qp.nominal_theta())
        self._px = qp.P.data.copy()
        q_c, l_c, u_c, _ = self.condensed.data(data.q, data.l, data.u)
        self._osqp = osqp.OSQP()
        self._osqp.setup(self.condensed.P, q_c, self.condensed.A, l_c, u_c, verbose=False,
                         **self.settings.osqp_settings())

    def solve(self, theta) -> SolveResult:
        start = time.perf_counter()
        data, reason = evaluate_checked(self.qp, theta)
        if reason is not None:
            return failed_result(f"{self.qp.name}: {reason}", time.perf_counter() - start)
        update = {}
        if data.Px is not None and not (data.Px == self._px).all():
            self._px[:] = data.Px
            self.condensed.set_cost(data.Px)
            update["Px"] = self.condensed.P.data
        q_c, l_c, u_c, c = self.condensed.data(data.q, data.l, data.u)
        self._osqp.update(q=q_c, l=l_c, u=u_c, **update)
        result = self._osqp.solve(raise_error=False)
        info = result.info
        z = self.condensed.expand(result.x, c) if result.x is not None else np.full(self.qp.n, np.nan)
        return make_result(z, osqp_status(info.status_val), info.iter,
                           time.perf_counter() - start, info.obj_val)

    def shift_warm_start(self, steps: int) -> None:
        """No-op: the condensed baseline keeps OSQP's plain warm start."""


def condensed_factory(config: Config, settings: SolverParams | None = None):
    """(problem name, N) ──► a CondensedSolver: the baseline's counterpart of solver_factory.

    The baseline is the paper's formulation: ``solver.problems`` (reformulations, per-problem
    settings, an iteration budget with a fallback) is the sparse solvers' and left out here."""
    paper = config.with_overrides({"solver.problems": {}})

    def make(name: str, horizon: int) -> CondensedSolver:
        return CondensedSolver(build_problem(name, paper, horizon),
                               settings or paper.solver.for_problem(name))

    return make
