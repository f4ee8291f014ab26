"""The vehicle interface of a deployed agent: read the state, apply a command.

A real autopilot bridge (MAVLink, ROS, ...) implements :class:`Vehicle`: ``read_state(step)``
returns the latest estimate at the start of step ``step`` and ``apply(step, command)`` hands
the command over, to be held until the next one. The simulated vehicles below wrap the plant
of their one vehicle (:mod:`dmpc_codegen.plants`), as the paper's HIL tests simulated the
boat: the plant advances one sample period per step of the agent's clock, holding the last
command through any step the loop missed, so it runs in lock-step with the wall clock.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ..config import Config
from ..plants import Plant, UAVPlant, USVPlant


class Vehicle(Protocol):
    def read_state(self, step: int): ...

    def apply(self, step: int, command: np.ndarray) -> None: ...

    def close(self) -> None: ...

    def counters(self) -> dict:
        """What the vehicle's bridge counted (set-points, fail-safes, ...), for the log."""
        ...


class SimulatedVehicle:
    """A :class:`Vehicle` over a plant: steps it up to the requested step (ZOH command)."""

    def __init__(self, plant: Plant, nu: int):
        self.plant = plant
        self.step = 0
        self.command = np.zeros(nu)

    def _advance_to(self, step: int) -> None:
        if step < self.step:
            raise ValueError(f"time runs forward: step {step} after {self.step}")
        while self.step < step:
            self.plant.step(self.command)
            self.step += 1

    def read_state(self, step: int):
        """What the plant's sensors read at the start of ``step``."""
        self._advance_to(step)
        return self.plant.measure()

    def true_state(self):
        """The plant's true state (for logs beside the measurement)."""
        return self.plant.state

    def apply(self, step: int, command: np.ndarray) -> None:
        self._advance_to(step)
        self.command = np.array(command, dtype=float)

    def close(self) -> None:
        pass

    def counters(self) -> dict:
        return {}


def simulated_uav(config: Config) -> SimulatedVehicle:
    """The UAV plant; command [a_x, a_y, w_cmd], reads a UAVMeasurement."""
    return SimulatedVehicle(UAVPlant(config), UAVPlant.NU)


def simulated_usv(config: Config) -> SimulatedVehicle:
    """The USV plant; command [a_x, a_y], reads x_b."""
    return SimulatedVehicle(USVPlant(config), USVPlant.NU)


def simulated_vehicle(role: str, config: Config) -> SimulatedVehicle:
    return simulated_uav(config) if role == "uav" else simulated_usv(config)
