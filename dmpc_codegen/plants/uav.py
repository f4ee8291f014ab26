"""The UAV plant: the vehicle in its world (``config.world``).

Command [a_x, a_y, w_cmd] (the agents' a* and w_cmd). At the world's defaults this is the
controller's own discretized linear models with the exact state as measurement; otherwise
:class:`~dmpc_codegen.world.vehicles.UAVWorld` flies the quadrotor (or the linear models)
through the wind above the moving pad and measures through noisy, delayed fixes.
"""

from __future__ import annotations

import numpy as np

from ..config import Config
from ..measurement import UAVMeasurement
from ..world.vehicles import UAVState, UAVWorld


class UAVPlant:
    """The true UAV: ``step(command)`` advances T_s; ``measure()`` is its agent's view."""

    NU = 3

    def __init__(self, config: Config, state: UAVState | None = None, steps: int = 0):
        self.sample_time = config.sample_time
        initial = config.initial
        x_h, x_v = (state.x_h, state.x_v) if state else (initial.x_h(), initial.x_v())
        self.world = UAVWorld(config, config.world, x_h, x_v, steps)

    @property
    def steps(self) -> int:
        return self.world.steps

    @property
    def state(self) -> UAVState:
        return self.world.truth

    def exchanged_state(self) -> np.ndarray:
        """The true x_h: the state the agents exchange (a simulated vehicle's start state)."""
        return self.world.truth.x_h

    def step(self, command: np.ndarray) -> None:
        self.world.step(command)

    def measure(self) -> UAVMeasurement:
        return UAVMeasurement(*self.world.estimate())
