"""The vehicle interface of a deployed agent: read the state, apply a command.

A real autopilot bridge (MAVLink, ROS, ...) implements :class:`Vehicle`: ``read_state(step)``
returns the latest estimate at the start of step ``step`` and ``apply(step, command)`` hands
the command over, to be held until the next one; ``start_state()`` is what the handshake
tells the other agent (UAV x_h, USV x_b, read now), ``standby()`` keeps the vehicle as it is
while the agent waits for the start; ``hold(reason)`` ends the MPC's command
for good and makes the vehicle hold where it is (a MAVLink autopilot's hold mode). The simulated vehicles below wrap the plant
of their one vehicle (:mod:`dmpc_codegen.plants`), as the paper's HIL tests simulated the
boat: the plant advances one sample period per step of the agent's clock, holding the last
command through any step the loop missed, so it runs in lock-step with the wall clock.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from ..config import Config
from ..plants import Plant, UAVPlant, USVPlant
from ..plants.base import hold_acceleration


class Vehicle(Protocol):
    def read_state(self, step: int): ...

    def start_state(self) -> np.ndarray:
        """The state the other agent assumes until this one's first message: x_h or x_b."""
        ...

    def standby(self) -> None:
        """Called at least every 0.1 s while the agent waits for its peer and the start: keep
        the vehicle as the take-over left it (a MAVLink autopilot needs set-points)."""
        ...

    def apply(self, step: int, command: np.ndarray) -> None: ...

    def hold(self, reason: str) -> None:
        """Stop following commands for good and hold (the agent has no command left)."""
        ...

    def close(self, reason) -> None:
        """The agent stopped, for ``reason`` (the runner's stop reason): end the flight."""
        ...

    def counters(self) -> dict:
        """What the vehicle's bridge counted (set-points, fail-safes, ...), for the log."""
        ...


class SimulatedVehicle:
    """A :class:`Vehicle` over a plant: steps it up to the requested step (ZOH command).

    ``reported(state)`` maps the plant's true state to :meth:`start_state`'s x_h or x_b.
    The hold (the equivalent of an autopilot's position hold): from :meth:`hold` on, every
    step commands a = −k v within the acceleration limit and, for the UAV, w_cmd = 0 (keep
    the altitude), whatever the agent applies.
    """

    def __init__(self, plant: Plant, nu: int, reported: Callable[[object], np.ndarray],
                 max_acceleration: float):
        self.plant = plant
        self.step = 0
        self.command = np.zeros(nu)
        self.reported, self.max_acceleration = reported, max_acceleration
        self.held: str | None = None

    def _advance_to(self, step: int) -> None:
        if step < self.step:
            raise ValueError(f"time runs forward: step {step} after {self.step}")
        while self.step < step:
            if self.held:
                self.command = self._hold_command()
            self.plant.step(self.command)
            self.step += 1

    def _hold_command(self) -> np.ndarray:
        velocity = np.asarray(self.reported(self.plant.state), dtype=float)[2:4]
        a = hold_acceleration(velocity, self.max_acceleration)
        return np.concatenate([a, np.zeros(len(self.command) - 2)])

    def start_state(self) -> np.ndarray:
        """x_h or x_b of the plant's true state (``initial.*`` before the first step)."""
        return np.array(self.reported(self.plant.state), dtype=float)

    def read_state(self, step: int):
        """What the plant's sensors read at the start of ``step``."""
        self._advance_to(step)
        return self.plant.measure()

    def true_state(self):
        """The plant's true state (for logs beside the measurement)."""
        return self.plant.state

    def apply(self, step: int, command: np.ndarray) -> None:
        self._advance_to(step)
        if not self.held:
            self.command = np.array(command, dtype=float)

    def standby(self) -> None:
        """Nothing to keep alive: the plant only moves when the agent's steps advance it."""

    def hold(self, reason: str) -> None:
        self.held = self.held or reason

    def close(self, reason) -> None:
        pass

    def counters(self) -> dict:
        return {"holds": int(self.held is not None)}


def simulated_uav(config: Config, plant: UAVPlant | None = None) -> SimulatedVehicle:
    """The UAV plant (default: at ``initial.*``); command [a_x, a_y, w_cmd], reads a
    UAVMeasurement."""
    return SimulatedVehicle(plant or UAVPlant(config), UAVPlant.NU, lambda s: s.x_h,
                            config.uav.max_acceleration)


def simulated_usv(config: Config, plant: USVPlant | None = None) -> SimulatedVehicle:
    """The USV plant (default: at ``initial.*``); command [a_x, a_y], reads x_b."""
    return SimulatedVehicle(plant or USVPlant(config), USVPlant.NU, lambda s: s.x_b,
                            config.usv.max_acceleration)


def simulated_vehicle(role: str, config: Config) -> SimulatedVehicle:
    return simulated_uav(config) if role == "uav" else simulated_usv(config)
