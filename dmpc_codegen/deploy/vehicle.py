"""The vehicle interface of a deployed agent: read the state, apply a command.

A real autopilot bridge (MAVLink, ROS, ...) implements :class:`Vehicle`: ``read_state(step)``
returns the latest estimate at the start of step ``step`` and ``apply(step, command)`` hands
the command over, to be held until the next one. The simulated vehicles below wrap the
discretized plant model of their one vehicle, as the paper's HIL tests simulated the boat:
the model advances one sample period per step of the agent's clock, holding the last
command through any step the loop missed, so it runs in lock-step with the wall clock.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ..agents import UAVMeasurement
from ..config import Config
from ..models import uav_horizontal, uav_vertical, usv


class Vehicle(Protocol):
    def read_state(self, step: int): ...

    def apply(self, step: int, command: np.ndarray) -> None: ...

    def close(self) -> None: ...


class _Simulated:
    """Advances ``self.x`` by the model at every step up to the requested one (ZOH command)."""

    def __init__(self, nu: int):
        self.step = 0
        self.command = np.zeros(nu)

    def _advance_to(self, step: int) -> None:
        if step < self.step:
            raise ValueError(f"time runs forward: step {step} after {self.step}")
        while self.step < step:
            self._model_step(self.command)
            self.step += 1

    def apply(self, step: int, command: np.ndarray) -> None:
        self._advance_to(step)
        self.command = np.array(command, dtype=float)

    def close(self) -> None:
        pass


class SimulatedUAV(_Simulated):
    """The UAV's horizontal and vertical models; command [a_x, a_y, w_cmd]."""

    def __init__(self, config: Config):
        super().__init__(3)
        self.h, self.v = uav_horizontal(config), uav_vertical(config)
        self.x_h, self.x_v = config.initial.x_h(), config.initial.x_v()

    def _model_step(self, command: np.ndarray) -> None:
        self.x_h = self.h.step(self.x_h, command[:2])
        self.x_v = self.v.step(self.x_v, command[2:3])

    def read_state(self, step: int) -> UAVMeasurement:
        self._advance_to(step)
        return UAVMeasurement(self.x_h.copy(), self.x_v.copy())


class SimulatedUSV(_Simulated):
    """The USV's model; command [a_x, a_y]."""

    def __init__(self, config: Config):
        super().__init__(2)
        self.b = usv(config)
        self.x_b = config.initial.x_b()

    def _model_step(self, command: np.ndarray) -> None:
        self.x_b = self.b.step(self.x_b, command)

    def read_state(self, step: int) -> np.ndarray:
        self._advance_to(step)
        return self.x_b.copy()


def simulated_vehicle(role: str, config: Config):
    return SimulatedUAV(config) if role == "uav" else SimulatedUSV(config)
