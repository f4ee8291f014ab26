"""The USV plant: today the controller's own discretized linear model of the boat.

Command [a_x, a_y]. The measurement is the exact state x_b = [p_x, p_y, v_x, v_y].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import Config
from ..models import usv


@dataclass
class USVState:
    x_b: np.ndarray
    """Centre of motion [p_x, p_y, v_x, v_y]."""

    def copy(self) -> USVState:
        return USVState(self.x_b.copy())


class USVPlant:
    """x_b⁺ = A_b x_b + B_b a."""

    NU = 2

    def __init__(self, config: Config, state: USVState | None = None, steps: int = 0):
        self.sample_time = config.sample_time
        self.model = usv(config)
        self._state = state.copy() if state else USVState(config.initial.x_b())
        self.steps = steps

    @property
    def state(self) -> USVState:
        return self._state.copy()

    def step(self, command: np.ndarray) -> None:
        self._state = USVState(self.model.step(self._state.x_b, np.asarray(command, dtype=float)))
        self.steps += 1

    def measure(self) -> np.ndarray:
        return self._state.x_b.copy()
