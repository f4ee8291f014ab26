"""The safety region of Fig. 2, shared by problem (2) and the simulator's violation check.

With h the height above the deck and d the horizontal distance between the vehicles:
d ≥ d_s ⇒ h ≥ h_s;  d_l ≤ d < d_s ⇒ h ≥ h_s (d − d_l)/(d_s − d_l);  d < d_l ⇒ h ≥ 0.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .config import SafetyParams


def _is_symbolic(d) -> bool:
    return isinstance(d, (ca.SX, ca.MX, ca.DM))


def min_height(d, safety: SafetyParams):
    """Lowest safe height h_min(d) = h_s·clip((d − d_l)/(d_s − d_l), 0, 1).

    Works on numbers, numpy arrays and CasADi expressions alike.
    """
    ramp = (d - safety.d_l) / (safety.d_s - safety.d_l)
    if _is_symbolic(d):
        return safety.h_s * ca.fmin(ca.fmax(ramp, 0.0), 1.0)
    return safety.h_s * np.clip(ramp, 0.0, 1.0)


def planned_min_height(d, safety: SafetyParams):
    """The height problems (2) and (4) plan for: h_min(d) + backoff_m where d ≥ d_l, else 0.

    The back-off keeps solver tolerance and tracking error outside the dangerous region; it
    stops at the landing disc (d < d_l), where the deck h = 0 must stay reachable.
    """
    if _is_symbolic(d):
        return min_height(d, safety) + ca.if_else(d >= safety.d_l, safety.backoff_m, 0.0)
    return min_height(d, safety) + np.where(np.asarray(d) >= safety.d_l, safety.backoff_m, 0.0)


def safety_margin(h, d, safety: SafetyParams):
    """h − h_min(d): negative where the UAV is inside the dangerous region."""
    return h - min_height(d, safety)


def landing_allowed(d, safety: SafetyParams):
    """b = 1 iff d < d_s: the vertical cost (2) pulls the UAV down only there."""
    if _is_symbolic(d):
        return ca.if_else(d < safety.d_s, 1.0, 0.0)
    return (np.asarray(d) < safety.d_s).astype(float)


def distances_to_plan_with(d, may_descend: bool, safety: SafetyParams):
    """d̄ as problems (2) and (4) take it: d̄ + distance_backoff_m (the horizontal error the
    predicted distance may carry: the region's ramp turns 1 cm of it into h_s/(d_s − d_l)
    = 4 cm of height), and at least d_s everywhere when the UAV may not descend (nothing
    heard from the USV yet, wind over the limit)."""
    if safety.distance_backoff_m:  # 0: the paper's d̄, untouched
        d = np.asarray(d, dtype=float) + safety.distance_backoff_m
    return d if may_descend else np.maximum(d, safety.d_s)
