"""The safety margin recomputed from logged true states, independently of the code under test."""

import numpy as np


def true_margins(rows, safety) -> np.ndarray:
    """h − h_min(d) per row, h_min the safety region's bound at the logged distance d."""
    d = np.array([np.hypot(r["uav_x"] - r["usv_x"], r["uav_y"] - r["usv_y"]) for r in rows])
    h = np.array([r["uav_h"] for r in rows])
    bound = np.where(d >= safety.d_s, safety.h_s,
                     np.where(d >= safety.d_l,
                              safety.h_s * (d - safety.d_l) / (safety.d_s - safety.d_l), 0))
    return h - bound
