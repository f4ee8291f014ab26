"""The simulated vehicles: the discretized linear models, stepped at T_s."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import Config
from ..models import uav_horizontal, uav_vertical, usv


@dataclass
class PlantState:
    x_h: np.ndarray
    """UAV horizontal [p_x, p_y, u, v]."""
    x_v: np.ndarray
    """UAV vertical [h, w]."""
    x_b: np.ndarray
    """USV [p_x, p_y, v_x, v_y]."""

    @property
    def distance(self) -> float:
        """d: horizontal distance between the vehicles."""
        return float(np.linalg.norm(self.x_h[:2] - self.x_b[:2]))


class Plant:
    def __init__(self, config: Config):
        self.h, self.v, self.b = uav_horizontal(config), uav_vertical(config), usv(config)
        init = config.initial
        self.state = PlantState(init.x_h(), init.x_v(), init.x_b())

    def step(self, uav_command: np.ndarray, usv_command: np.ndarray) -> PlantState:
        s = self.state
        self.state = PlantState(self.h.step(s.x_h, uav_command[:2]),
                                self.v.step(s.x_v, uav_command[2:3]),
                                self.b.step(s.x_b, usv_command))
        return self.state
