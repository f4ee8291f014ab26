"""Low-level commands from the QP solutions (the roll/pitch map lives in models)."""

from __future__ import annotations

import numpy as np

from ..models import GRAVITY, attitude_commands  # noqa: F401  (re-exported)


def horizontal_distances(x_h: np.ndarray, x_b: np.ndarray) -> np.ndarray:
    """d̄[k] = ‖p_h[k] − p_b[k]‖ over two trajectories of equal length."""
    return np.linalg.norm(x_h[:, :2] - x_b[:, :2], axis=1)
