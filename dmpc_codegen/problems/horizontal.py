"""Horizontal problems: (1) centralized and (3) distributed for the UAV (h) and the USV (b).

Stage cost l = q‖p_self − p_other‖² + r‖u‖² (+ m_b = W‖v_b − v_des‖² for the USV) with the
terminal cost j = l on x_N (terminal P = Q). Velocity bounds are soft, inputs are hard.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import scipy.linalg

from ..config import Config
from ..models import LinearModel, uav_horizontal, usv
from ..qp import StageSpec
from ..roles import Role
from . import rows as R

_MODELS = {Role.UAV: uav_horizontal, Role.USV: usv}
"""role ──► its horizontal model (the controller's own)."""


def _desired_velocity_weight(config: Config) -> float:
    """m_b is off (weight 0) when usv.desired_velocity is null."""
    return 0.0 if config.usv.desired_velocity is None else config.usv.desired_velocity_weight


def _velocity_rows(x, s, max_speed):
    return R.soft_box(x[2:4], s, -max_speed, max_speed)


def _tracking_cost(config: Config, p_self, p_other, u, s):
    c = config.cost
    return (c.position_weight * ca.sumsqr(p_self - p_other) + c.input_weight * ca.sumsqr(u)
            + R.slack_cost(s, c.slack_weight, c.slack_quadratic_weight))


def _nominal_x(N: int, position) -> np.ndarray:
    x = np.zeros((N + 1, 4))
    x[:, :2] = position
    return x


def distributed(config: Config, side: str) -> StageSpec:
    """Problem (3) for ``side`` 'uav' (self = h, other = b) or 'usv' (self = b, other = h).

    θ = [x0 (4), x_other = x̂_other[0..N] (N+1 × 4)] (+ v_des (2) for the USV).
    Stage parameter p_k = [x̂_other[k] (4), v_des (2)].
    """
    role = Role.parse(side, "side")
    model: LinearModel = _MODELS[role](config)
    bounds = role.params(config)
    secondary = role.spec.tracks_desired_velocity
    weight = _desired_velocity_weight(config) if secondary else 0.0

    def cost(w, p):
        x, u, s = w[0:4], w[4:6], w[6:8]
        return (_tracking_cost(config, x[0:2], p[0:2], u, s)
                + weight * ca.sumsqr(x[2:4] - p[4:6]))

    def constraints(w, p):
        x, u, s = w[0:4], w[4:6], w[6:8]
        return R.combine(R.box(u, bounds.max_acceleration),
                         _velocity_rows(x, s, bounds.max_speed), R.nonnegative(s))

    def theta_shapes(N):
        shapes = [("x0", (4,)), ("x_other", (N + 1, 4))]
        return shapes + [("v_des", (2,))] if secondary else shapes

    def assemble(fields, N):
        v_des = fields["v_des"] if secondary else ca.MX.zeros(2)
        return fields["x0"], ca.vertcat(fields["x_other"], ca.repmat(v_des, 1, N + 1))

    def nominal(N):
        values = {"x0": np.zeros(4), "x_other": _nominal_x(N, [1.0, 1.0])}
        return values | {"v_des": np.zeros(2)} if secondary else values

    return StageSpec(f"distributed_{side}", model.A, model.B, 2, 6, cost, constraints,
                     theta_shapes, assemble, nominal, {"x": (0, 4), "u": (4, 6), "s": (6, 8)})


def centralized(config: Config) -> StageSpec:
    """Problem (1): both vehicles' horizontal motion in one QP, solved on the UAV.

    w_k = [x_h (4), x_b (4), u_h (2), u_b (2), s (4)]; θ = [x0_h (4), x0_b (4), v_des (2)];
    stage parameter p_k = v_des.
    """
    h, b = uav_horizontal(config), usv(config)
    weight = _desired_velocity_weight(config)

    def cost(w, p):
        x_h, x_b, u, s = w[0:4], w[4:8], w[8:12], w[12:16]
        return (_tracking_cost(config, x_h[0:2], x_b[0:2], u, s)
                + weight * ca.sumsqr(x_b[2:4] - p[0:2]))

    def constraints(w, p):
        x_h, x_b, u_h, u_b, s = w[0:4], w[4:8], w[8:10], w[10:12], w[12:16]
        return R.combine(R.box(u_h, config.uav.max_acceleration),
                         R.box(u_b, config.usv.max_acceleration),
                         _velocity_rows(x_h, s[0:2], config.uav.max_speed),
                         _velocity_rows(x_b, s[2:4], config.usv.max_speed),
                         R.nonnegative(s))

    def theta_shapes(N):
        return [("x0_h", (4,)), ("x0_b", (4,)), ("v_des", (2,))]

    def assemble(fields, N):
        return ca.vertcat(fields["x0_h"], fields["x0_b"]), ca.repmat(fields["v_des"], 1, N + 1)

    def nominal(N):
        return {"x0_h": np.zeros(4), "x0_b": np.array([1.0, 1.0, 0, 0]), "v_des": np.zeros(2)}

    A = scipy.linalg.block_diag(h.A, b.A)
    B = scipy.linalg.block_diag(h.B, b.B)
    blocks = {"x_h": (0, 4), "x_b": (4, 8), "u_h": (8, 10), "u_b": (10, 12), "s": (12, 16)}
    return StageSpec("centralized", A, B, 4, 2, cost, constraints, theta_shapes, assemble,
                     nominal, blocks)
