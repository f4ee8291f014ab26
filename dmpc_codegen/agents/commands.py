"""Low-level commands from the QP solutions: roll/pitch from a* and w_cmd."""

from __future__ import annotations

import numpy as np

from ..config import VerticalParams

GRAVITY = 9.81


def attitude_commands(a: np.ndarray, w_cmd: float, w: float, vertical: VerticalParams):
    """(φ_cmd, θ_cmd): θ = atan(a_x / (g + (k_w w_cmd − w)/τ_w)), φ = atan(−a_y / (…))."""
    thrust = GRAVITY + (vertical.k_w * w_cmd - w) / vertical.tau_w
    return float(np.arctan(-a[1] / thrust)), float(np.arctan(a[0] / thrust))


def horizontal_distances(x_h: np.ndarray, x_b: np.ndarray) -> np.ndarray:
    """d̄[k] = ‖p_h[k] − p_b[k]‖ over two trajectories of equal length."""
    return np.linalg.norm(x_h[:, :2] - x_b[:, :2], axis=1)
