"""ENU (the project: x east, y north, z up) ⇄ MAVLink local NED (x north, y east, z down).

The map (x, y, z) ↦ (y, x, −z) is its own inverse, so one function serves both directions.
Both vehicles' local frames must share one origin: the agents send SET_GPS_GLOBAL_ORIGIN
with the same ``--origin`` to both autopilots (see the README's *Flying with PX4*).
"""

from __future__ import annotations

import numpy as np


def swap_enu_ned(v) -> np.ndarray:
    """ENU ──► NED, or NED ──► ENU: (a, b, c) ↦ (b, a, −c); 2-D vectors swap only."""
    v = np.asarray(v, dtype=float)
    if v.shape[-1] == 2:
        return v[..., ::-1].copy()
    if v.shape[-1] != 3:
        raise ValueError(f"expected 2- or 3-vectors, got shape {v.shape}")
    return np.stack([v[..., 1], v[..., 0], -v[..., 2]], axis=-1)
