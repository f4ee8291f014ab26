"""The predicted deck in the vertical problems (2) and (4, σ = v): ``landing.deck: predicted``.

The height is measured to the predicted pad, h[k] = z[k] − ẑ_pad[k], and its rate is the
closing speed w[k] − ż̂_pad[k]. With the UAV's own vertical state s = [z, w] following the
paper's model s⁺ = A s + B u and the pad's predicted π[k] = [ẑ_pad[k], ż̂_pad[k]], the
relative state r = s − π follows r[k+1] = A r[k] + B u[k] + (A π[k] − π[k+1]): the same
problem with an affine drift from the forecast. The touchdown row −ḣ ≤ k_l·h − w_min_land
then limits the closing speed, and the cost pulls the height above the moving pad to 0.

θ gains ``pad`` (N+1 × 2: [ẑ_pad, ż̂_pad], any common height offset), ``pad_margin`` (N+1:
κσ of the forecast's height, kept above h_min(d) outside the landing disc) and ``floor``
(N+1: a lower bound on h, the decision height while the UAV waits for a window, 0 after it
commits); the safety row becomes h ≥ max(h_min(d) + backoff + margin [d ≥ d_l], floor), and
the soft speed bound stays on the UAV's own speed, w_min ≤ ḣ + ż̂_pad ≤ w_max.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..config import Config
from ..safety import planned_min_height

DECK_FIELDS = ("pad", "pad_margin", "floor")
"""The θ fields the predicted deck adds, in order, after the problem's own."""


def deck_predicted(config: Config) -> bool:
    return config.landing.deck == "predicted"


def touchdown_row(config: Config) -> tuple[float, float]:
    """(k_l, w_min_land) of the touchdown row ḣ + k_l·h ≥ w_min_land: the UAV's own
    (uav.vertical) with a fixed deck; with the predicted deck, ``landing.touchdown_k_l`` and
    −``landing.touchdown_closing_mps`` where set (the row then acts on the closing speed)."""
    v, landing = config.uav.vertical, config.landing
    if not deck_predicted(config):
        return v.k_l, v.w_min_land
    k_l = v.k_l if landing.touchdown_k_l is None else landing.touchdown_k_l
    closing = -v.w_min_land if landing.touchdown_closing_mps is None else landing.touchdown_closing_mps
    return k_l, -closing


def deck_shapes(N: int) -> list[tuple[str, tuple[int, ...]]]:
    return [("pad", (N + 1, 2)), ("pad_margin", (N + 1,)), ("floor", (N + 1,))]


def deck_nominal(N: int) -> dict[str, np.ndarray]:
    return {"pad": np.zeros((N + 1, 2)), "pad_margin": np.zeros(N + 1), "floor": np.zeros(N + 1)}


DECK_STAGE_PARAMS = 3
"""Rows the deck adds to the stage parameter: [margin, floor, ż̂_pad]."""


def deck_stage_rows(fields: dict) -> ca.MX:
    """The stage parameter rows [margin; floor; ż̂_pad] (3 × (N+1))."""
    return ca.vertcat(fields["pad_margin"].T, fields["floor"].T, fields["pad"][1, :])


def own_speed_bounds(pad_speed, w_min: float, w_max: float):
    """The bounds on the closing speed ḣ that keep the UAV's own w = ḣ + ż̂_pad in
    [w_min, w_max]."""
    return w_min - pad_speed, w_max - pad_speed


def deck_drift(A: np.ndarray):
    """(θ fields, N) ↦ c (2 × N) = A π[k] − π[k+1]."""
    def drift(fields, N):
        pad = fields["pad"]  # 2 × (N+1): column k is π[k]
        return ca.mtimes(ca.DM(A), pad[:, :N]) - pad[:, 1:]
    return drift


def safe_height(d, margin, floor, config: Config):
    """The lower bound of the safety row with the predicted deck (CasADi, per stage)."""
    region = planned_min_height(d, config.safety) + ca.if_else(d >= config.safety.d_l, margin, 0.0)
    return ca.fmax(region, floor)
