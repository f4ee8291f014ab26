"""An independent, naive formulation of problems (1)–(4), solved with Clarabel.

Written from the paper's equations with dense per-stage loops, sharing nothing with
dmpc_codegen.qp except the model matrices; used to check the sparse parametric QPs.
"""

from __future__ import annotations

import clarabel
import numpy as np
import scipy.sparse as sp

from dmpc_codegen.config import Config
from dmpc_codegen.models import model_for


class DenseQP:
    def __init__(self):
        self.n = 0
        self.P, self.q = {}, {}
        self.eq, self.le = [], []  # (coefficients {index: value}, rhs)

    def var(self, *shape):
        size = int(np.prod(shape))
        idx = np.arange(self.n, self.n + size).reshape(shape)
        self.n += size
        return idx

    def square(self, idx, weight, target=0.0):
        """weight·(z[idx] − target)²."""
        self.P[(idx, idx)] = self.P.get((idx, idx), 0.0) + 2 * weight
        self.q[idx] = self.q.get(idx, 0.0) - 2 * weight * target

    def linear(self, idx, c):
        self.q[idx] = self.q.get(idx, 0.0) + c

    def equal(self, coeffs, rhs):
        self.eq.append((coeffs, rhs))

    def at_most(self, coeffs, rhs):
        self.le.append((coeffs, rhs))

    def at_least(self, coeffs, rhs):
        self.le.append(({i: -c for i, c in coeffs.items()}, -rhs))

    def solve(self) -> np.ndarray:
        rows = self.eq + self.le
        A = sp.lil_matrix((len(rows), self.n))
        for r, (coeffs, _) in enumerate(rows):
            for i, c in coeffs.items():
                A[r, i] += c
        b = np.array([rhs for _, rhs in rows])
        keys = list(self.P)
        P = sp.csc_matrix(([self.P[k] for k in keys], ([k[0] for k in keys], [k[1] for k in keys])),
                          shape=(self.n, self.n))
        q = np.zeros(self.n)
        for i, c in self.q.items():
            q[i] += c
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-10
        cones = [clarabel.ZeroConeT(len(self.eq)), clarabel.NonnegativeConeT(len(self.le))]
        solution = clarabel.DefaultSolver(P, q, A.tocsc(), b, cones, settings).solve()
        assert str(solution.status) == "Solved", solution.status
        return np.array(solution.x)


def _safe_height(d: float, s) -> float:
    """Fig. 2, case by case, raised by the back-off outside the landing disc."""
    if d >= s.d_s:
        return s.h_s + s.backoff_m
    if d >= s.d_l:
        return s.h_s * (d - s.d_l) / (s.d_s - s.d_l) + s.backoff_m
    return 0.0


def _dynamics(qp, X, U, A, B, x0):
    N = X.shape[0] - 1
    for i in range(X.shape[1]):
        qp.equal({X[0, i]: 1.0}, x0[i])
    for k in range(N):
        for i in range(X.shape[1]):
            coeffs = {X[k + 1, i]: 1.0}
            for j in range(X.shape[1]):
                if A[i, j]:
                    coeffs[X[k, j]] = coeffs.get(X[k, j], 0.0) - A[i, j]
            for j in range(U.shape[1]):
                if B[i, j]:
                    coeffs[U[k, j]] = -B[i, j]
            qp.equal(coeffs, 0.0)


def _box(qp, idx, lo, hi):
    qp.at_most({idx: 1.0}, hi)
    qp.at_least({idx: 1.0}, lo)


def _soft_speed(qp, speed_idx, slack_idx, limit, c):
    qp.at_most({speed_idx: 1.0, slack_idx: -1.0}, limit)
    qp.at_least({speed_idx: 1.0, slack_idx: 1.0}, -limit)
    qp.at_least({slack_idx: 1.0}, 0.0)
    qp.linear(slack_idx, c.slack_weight)
    qp.square(slack_idx, c.slack_quadratic_weight)


def _vehicle(qp, config, sigma, N, x0):
    model = model_for(sigma, config)
    X, U, S = qp.var(N + 1, 4), qp.var(N + 1, 2), qp.var(N + 1, 2)
    _dynamics(qp, X, U, model.A, model.B, x0)
    params = config.uav if sigma == "h" else config.usv
    for k in range(N + 1):
        for i in range(2):
            _box(qp, U[k, i], -params.max_acceleration, params.max_acceleration)
            qp.square(U[k, i], config.cost.input_weight)
            _soft_speed(qp, X[k, 2 + i], S[k, i], params.max_speed, config.cost)
    return X, U


def distributed(config: Config, side: str, N: int, theta: dict) -> dict:
    qp = DenseQP()
    X, U = _vehicle(qp, config, "h" if side == "uav" else "b", N, theta["x0"])
    w_des = config.usv.desired_velocity_weight if config.usv.desired_velocity else 0.0
    for k in range(N + 1):
        for i in range(2):
            qp.square(X[k, i], config.cost.position_weight, theta["x_other"][k, i])
            if side == "usv" and w_des:
                qp.square(X[k, 2 + i], w_des, theta["v_des"][i])
    z = qp.solve()
    return {"x": z[X], "u": z[U[:N]]}


def centralized(config: Config, N: int, theta: dict) -> dict:
    qp = DenseQP()
    Xh, Uh = _vehicle(qp, config, "h", N, theta["x0_h"])
    Xb, Ub = _vehicle(qp, config, "b", N, theta["x0_b"])
    w_des = config.usv.desired_velocity_weight if config.usv.desired_velocity else 0.0
    for k in range(N + 1):
        for i in range(2):
            # q (p_h − p_b)² = q p_h² − 2q p_h p_b + q p_b²
            q = config.cost.position_weight
            qp.square(Xh[k, i], q)
            qp.square(Xb[k, i], q)
            qp.P[(Xh[k, i], Xb[k, i])] = -2 * q  # upper triangle: Xh indices come first
            if w_des:
                qp.square(Xb[k, 2 + i], w_des, theta["v_des"][i])
    z = qp.solve()
    return {"x_h": z[Xh], "x_b": z[Xb], "u_h": z[Uh[:N]], "u_b": z[Ub[:N]]}


def vertical(config: Config, N: int, theta: dict) -> dict:
    qp, v, c = DenseQP(), config.uav.vertical, config.cost
    model = model_for("v", config)
    X, U, S = qp.var(N + 1, 2), qp.var(N + 1, 1), qp.var(N + 1, 3)
    _dynamics(qp, X, U, model.A, model.B, theta["x0"])
    lo, hi = v.speed_bounds
    for k in range(N + 1):
        h, w, w_cmd = X[k, 0], X[k, 1], U[k, 0]
        qp.square(h, c.height_weight * theta["b"][k])
        qp.square(w_cmd, c.vertical_input_weight)
        _box(qp, w_cmd, lo, hi)
        qp.at_most({w: 1.0, S[k, 0]: -1.0}, hi)
        qp.at_least({w: 1.0, S[k, 0]: 1.0}, lo)
        qp.at_least({h: 1.0, S[k, 1]: 1.0}, _safe_height(theta["d"][k], config.safety))
        qp.at_most({w: -1.0, h: -v.k_l, S[k, 2]: -1.0}, -v.w_min_land)  # −w ≤ k_l h − w_min_land
        for j, weight in enumerate([c.slack_weight, c.safety_slack_weight, c.safety_slack_weight]):
            qp.at_least({S[k, j]: 1.0}, 0.0)
            qp.linear(S[k, j], weight)
            qp.square(S[k, j], c.slack_quadratic_weight)
    z = qp.solve()
    return {"x": z[X], "u": z[U[:N]]}


def inner(config: Config, sigma: str, N: int, theta: dict) -> dict:
    qp = DenseQP()
    model = model_for(sigma, config)
    weights = getattr(config.inner, sigma)
    X, U = qp.var(N + 1, model.nx), qp.var(N + 1, model.nu)
    _dynamics(qp, X, U, model.A, model.B, theta["x0"])
    if sigma == "v":
        lo, hi = config.uav.vertical.speed_bounds
    else:
        hi = (config.uav if sigma == "h" else config.usv).max_acceleration
        lo = -hi
    S = qp.var(N + 1, 1) if sigma == "v" else None
    for k in range(N + 1):
        for i in range(model.nx):
            qp.square(X[k, i], weights.state_weights[i], theta["x_ref"][k, i])
        for j in range(model.nu):
            qp.square(U[k, j], weights.input_weights[j], theta["u_ref"][min(k, N - 1), j])
            _box(qp, U[k, j], lo, hi)
        if S is not None:  # the safety region, soft, as in the vertical problem
            qp.at_least({X[k, 0]: 1.0, S[k, 0]: 1.0}, _safe_height(theta["d"][k], config.safety))
            qp.at_least({S[k, 0]: 1.0}, 0.0)
            qp.linear(S[k, 0], config.cost.safety_slack_weight)
            qp.square(S[k, 0], config.cost.slack_quadratic_weight)
    z = qp.solve()
    return {"x": z[X], "u": z[U[:N]]}


def solve_reference(name: str, config: Config, N: int, theta: dict) -> dict:
    if name == "centralized":
        return centralized(config, N, theta)
    if name.startswith("distributed_"):
        return distributed(config, name.split("_")[1], N, theta)
    if name == "vertical":
        return vertical(config, N, theta)
    return inner(config, name.split("_")[1], N, theta)
