"""Problem (4): the cascade's inner tracking problem for σ ∈ {h, b, v}.

l_in = ‖x − x_ref‖²_Q + ‖u − u_ref‖²_R with j_in = ‖x_N − x_ref[N]‖²_Q. As in the paper, the
state constraints are left to the outer problem; the input bounds stay (hard), since the
actuators cannot exceed them anyway. θ = [x0 (n_x), x_ref (N+1 × n_x), u_ref (N × n_u)].
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..config import Config
from ..models import model_for
from ..qp import StageSpec
from . import rows as R


def _input_bounds(config: Config, sigma: str) -> tuple[float, float]:
    if sigma == "v":
        return tuple(config.uav.vertical.speed_bounds)
    a_max = (config.uav if sigma == "h" else config.usv).max_acceleration
    return -a_max, a_max


def inner(config: Config, sigma: str) -> StageSpec:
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
