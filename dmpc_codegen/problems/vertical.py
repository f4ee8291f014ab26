"""Problem (2): the UAV's vertical motion given the predicted distances d̄ and gates b̄.

Stage cost l_v = b[k]·Q_v h² + R_v w_cmd² (so P's values depend on b̄). Stage rows:
w_cmd ∈ [w_min, w_max] (hard); w ∈ [w_min, w_max] (soft); the safety region
h ≥ h_min(d[k]) (soft, exact penalty); the touchdown constraint −w ≤ k_l·h − w_min_land
(soft). θ = [x0 = (h, w) (2), d = d̄[0..N] (N+1), b = b̄[0..N] (N+1)].
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..config import Config
from ..models import uav_vertical
from ..qp import StageSpec
from ..safety import planned_min_height
from . import rows as R
from .deck import (DECK_STAGE_PARAMS, deck_drift, deck_nominal, deck_predicted, deck_shapes,
                   deck_stage_rows, own_speed_bounds, safe_height, touchdown_row)


def vertical(config: Config) -> StageSpec:
    model = uav_vertical(config)
    v, c = config.uav.vertical, config.cost
    deck = deck_predicted(config)
    w_min, w_max = v.speed_bounds
    k_l, w_min_land = touchdown_row(config)

    def cost(w, p):
        h, w_cmd, s = w[0], w[2], w[3:6]
        return (p[1] * c.height_weight * h ** 2 + c.vertical_input_weight * w_cmd ** 2
                + R.slack_cost(s[0], c.slack_weight, c.slack_quadratic_weight)
                + R.slack_cost(s[1:3], c.safety_slack_weight, c.slack_quadratic_weight))

    def constraints(w, p):
        h, speed, w_cmd, s = w[0], w[1], w[2], w[3:6]
        return R.combine(
            ([w_cmd], [w_min], [w_max]),
            R.soft_box(speed, s[0], *(own_speed_bounds(p[4], w_min, w_max) if deck
                                     else (w_min, w_max))),
            R.soft_lower(h, s[1], safe_height(p[0], p[2], p[3], config) if deck
                         else planned_min_height(p[0], config.safety)),
            R.soft_lower(speed + k_l * h, s[2], w_min_land),
            R.nonnegative(s))

    def theta_shapes(N):
        return [("x0", (2,)), ("d", (N + 1,)), ("b", (N + 1,))] + (deck_shapes(N) if deck else [])

    def assemble(fields, N):
        params = ca.horzcat(fields["d"], fields["b"]).T
        return fields["x0"], ca.vertcat(params, deck_stage_rows(fields)) if deck else params

    def nominal(N):
        values = {"x0": np.array([1.0, 0.0]), "d": np.zeros(N + 1), "b": np.ones(N + 1)}
        return values | deck_nominal(N) if deck else values

    return StageSpec("vertical", model.A, model.B, 3, 2 + DECK_STAGE_PARAMS * deck, cost, constraints,
                     theta_shapes, assemble, nominal, {"x": (0, 2), "u": (2, 3), "s": (3, 6)},
                     drift=deck_drift(model.A) if deck else None)
