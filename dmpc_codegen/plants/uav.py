"""The UAV plant: today the controller's own discretized linear models (horizontal, vertical).

Command [a_x, a_y, w_cmd] (the agents' a* and w_cmd). The measurement is the exact state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..agents import UAVMeasurement
from ..config import Config
from ..models import uav_horizontal, uav_vertical


@dataclass
class UAVState:
    x_h: np.ndarray
    """Horizontal [p_x, p_y, u, v]."""
    x_v: np.ndarray
    """Vertical [h, w]: height above the deck and vertical speed."""

    def copy(self) -> UAVState:
        return UAVState(self.x_h.copy(), self.x_v.copy())


class UAVPlant:
    """x_h⁺ = A_h x_h + B_h a*,  x_v⁺ = A_v x_v + B_v w_cmd."""

    NU = 3

    def __init__(self, config: Config, state: UAVState | None = None, steps: int = 0):
        self.sample_time = config.sample_time
        self.horizontal, self.vertical = uav_horizontal(config), uav_vertical(config)
        initial = config.initial
        self._state = state.copy() if state else UAVState(initial.x_h(), initial.x_v())
        self.steps = steps

    @property
    def state(self) -> UAVState:
        return self._state.copy()

    def step(self, command: np.ndarray) -> None:
        command = np.asarray(command, dtype=float)
        s = self._state
        self._state = UAVState(self.horizontal.step(s.x_h, command[:2]),
                               self.vertical.step(s.x_v, command[2:3]))
        self.steps += 1

    def measure(self) -> UAVMeasurement:
        return UAVMeasurement(self._state.x_h.copy(), self._state.x_v.copy())
