"""What a vehicle's sensors (and estimator) deliver to its agent each step.

The UAV's is a :class:`UAVMeasurement`; the USV's is its x_b = [p_x, p_y, v_x, v_y] as an
array. Estimator outputs an agent will take per step (a disturbance estimate θ, a deck
forecast) join the measurement record here, so the vehicle that produces them, the agent turn
that passes them on and the agent that uses them share one declared type.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class UAVMeasurement:
    """Measured UAV state: x_h = [p_x, p_y, u, v], x_v = [h, w]."""

    x_h: np.ndarray
    x_v: np.ndarray

