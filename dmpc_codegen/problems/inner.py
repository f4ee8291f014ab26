"""Problem (4): the cascade's inner tracking problem for σ ∈ {h, b, v}.

l_in = ‖x − x_ref‖²_Q + ‖u − u_ref‖²_R with j_in = ‖x_N − x_ref[N]‖²_Q. The input bounds
stay (hard), since the actuators cannot exceed them anyway. θ = [x0 (n_x), x_ref (N+1 × n_x),
u_ref (N × n_u)], and for σ = v also d = d̄[0..N] (N+1).

The paper leaves every state constraint to the outer problem. The vertical one (σ = v) keeps
the safety region h ≥ h_min(d[k]) (soft, exact penalty, as in (2)) with d̄ from the newest
USV plan: the outer reference is planned against a USV prediction up to 2c + delay steps
old, and after a communication break that prediction can be off by decimetres while the
reference descends along the region's edge (measured: 8.8 cm inside it; see the agents'
note). The row is inactive whenever the reference is safe, so tracking is unchanged then.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..config import Config
from ..models import model_for
from ..qp import StageSpec
from ..safety import planned_min_height
from . import rows as R
from .deck import (DECK_STAGE_PARAMS, deck_drift, deck_nominal, deck_predicted, deck_shapes,
                   deck_stage_rows, safe_height)


def _input_bounds(config: Config, sigma: str) -> tuple[float, float]:
    if sigma == "v":
        return tuple(config.uav.vertical.speed_bounds)
    a_max = (config.uav if sigma == "h" else config.usv).max_acceleration
    return -a_max, a_max


def inner(config: Config, sigma: str) -> StageSpec:
    return inner_vertical(config) if sigma == "v" else _tracking(config, sigma)


def _tracking(config: Config, sigma: str) -> StageSpec:
    model = model_for(sigma, config)
    nx, nu = model.nx, model.nu
    weights = getattr(config.inner, sigma)
    Q, Rw = np.array(weights.state_weights), np.array(weights.input_weights)
    lower, upper = _input_bounds(config, sigma)

    def cost(w, p):
        x, u = w[:nx], w[nx:]
        return (ca.dot(ca.DM(Q), (x - p[:nx]) ** 2)
                + ca.dot(ca.DM(Rw), (u - p[nx:]) ** 2))

    def constraints(w, p):
        u = w[nx:]
        return [u], [lower * ca.DM.ones(nu)], [upper * ca.DM.ones(nu)]

    def theta_shapes(N):
        return [("x0", (nx,)), ("x_ref", (N + 1, nx)), ("u_ref", (N, nu))]

    def assemble(fields, N):
        # u_N only carries its cost; it tracks the last reference input.
        u_ref = ca.horzcat(fields["u_ref"], fields["u_ref"][:, -1])
        return fields["x0"], ca.vertcat(fields["x_ref"], u_ref)

    def nominal(N):
        return {"x0": np.zeros(nx), "x_ref": np.ones((N + 1, nx)), "u_ref": np.zeros((N, nu))}

    return StageSpec(f"inner_{sigma}", model.A, model.B, 0, nx + nu, cost, constraints,
                     theta_shapes, assemble, nominal, {"x": (0, nx), "u": (nx, nx + nu)})


def inner_vertical(config: Config) -> StageSpec:
    """Problem (4) for σ = v: track (h, w)_ref and w_cmd_ref, h ≥ h_min(d[k]) (soft)."""
    model = model_for("v", config)
    weights, c = config.inner.v, config.cost
    Q, Rw = np.array(weights.state_weights), np.array(weights.input_weights)
    lower, upper = _input_bounds(config, "v")
    deck = deck_predicted(config)

    def cost(w, p):
        return (ca.dot(ca.DM(Q), (w[:2] - p[:2]) ** 2) + Rw[0] * (w[2] - p[2]) ** 2
                + R.slack_cost(w[3], c.safety_slack_weight, c.slack_quadratic_weight))

    def constraints(w, p):
        bound = (safe_height(p[3], p[4], p[5], config) if deck
                 else planned_min_height(p[3], config.safety))
        return R.combine(([w[2]], [lower], [upper]), R.soft_lower(w[0], w[3], bound),
                         R.nonnegative(w[3]))

    def theta_shapes(N):
        shapes = [("x0", (2,)), ("x_ref", (N + 1, 2)), ("u_ref", (N, 1)), ("d", (N + 1,))]
        return shapes + (deck_shapes(N) if deck else [])

    def assemble(fields, N):
        u_ref = ca.horzcat(fields["u_ref"], fields["u_ref"][:, -1])
        params = ca.vertcat(fields["x_ref"], u_ref, fields["d"].T)
        return fields["x0"], ca.vertcat(params, deck_stage_rows(fields)) if deck else params

    def nominal(N):
        values = {"x0": np.zeros(2), "x_ref": np.ones((N + 1, 2)), "u_ref": np.zeros((N, 1)),
                  "d": np.zeros(N + 1)}
        return values | deck_nominal(N) if deck else values

    return StageSpec("inner_v", model.A, model.B, 1, 4 + DECK_STAGE_PARAMS * deck, cost, constraints,
                     theta_shapes, assemble, nominal, {"x": (0, 2), "u": (2, 3), "s": (3, 4)},
                     drift=deck_drift(model.A) if deck else None)
