"""Low-level commands from the QP solutions (the roll/pitch map lives in models)."""

from __future__ import annotations

import numpy as np

from ..models import GRAVITY, attitude_commands  # noqa: F401  (re-exported)


def horizontal_distances(x_h: np.ndarray, x_b: np.ndarray) -> np.ndarray:
    """d̄[k] = ‖p_h[k] − p_b[k]‖ over two trajectories of equal length."""
    return np.linalg.norm(x_h[:, :2] - x_b[:, :2], axis=1)


def plan_points(x_h: np.ndarray, x_v: np.ndarray) -> np.ndarray:
    """The UAV's plan in 3-D, rows [p_x, p_y, h]: x̄_h of problem (3) with the heights of
    x̄_v of problem (2) (both N+1 rows from the same step). The exchanged plan is x̄_h alone;
    this is what a recorder shows (StepOutput.info["plan_xyz"])."""
    return np.column_stack([x_h[:, :2], x_v[:, 0]])
