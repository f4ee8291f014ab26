"""Geometry of the agents' plans: distances between trajectories, the UAV's 3-D plan points.

(The roll/pitch commands of a solution are :func:`dmpc_codegen.models.attitude_commands`.)"""

from __future__ import annotations

import numpy as np


def horizontal_distances(x_h: np.ndarray, x_b: np.ndarray) -> np.ndarray:
    """d̄[k] = ‖p_h[k] − p_b[k]‖ over two trajectories of equal length."""
    diff = x_h[:, :2] - x_b[:, :2]
    # np.linalg.norm(diff, axis=1)'s own expression for real input, without its ~5 µs of
    # argument handling (twice a UAV step): the same numbers.
    return np.sqrt(np.add.reduce(diff * diff, axis=1))


def plan_points(x_h: np.ndarray, x_v: np.ndarray) -> np.ndarray:
    """The UAV's plan in 3-D, rows [p_x, p_y, h]: x̄_h of problem (3) with the heights of
    x̄_v of problem (2) (both N+1 rows from the same step). The exchanged plan is x̄_h alone;
    this is what a recorder shows (StepOutput.info["plan_xyz"])."""
    return np.column_stack([x_h[:, :2], x_v[:, 0]])
