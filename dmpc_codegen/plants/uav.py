"""The UAV plant: the vehicle in its world (``config.world``).

Command [a_x, a_y, w_cmd] (the agents' a* and w_cmd). At the world's defaults this is the
controller's own discretized linear models with the exact state as measurement; otherwise
:class:`~dmpc_codegen.world.vehicles.UAVWorld` flies the quadrotor (or the linear models)
through the wind above the moving pad and measures through noisy, delayed fixes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..agents import UAVMeasurement
from ..config import Config
from ..world.vehicles import UAVWorld


@dataclass
class UAVState:
    x_h: np.ndarray
    """Horizontal [p_x, p_y, u, v]."""
    x_v: np.ndarray
    """Vertical [h, ḣ]: height above the pad and its rate (ḣ = w in calm water)."""
    altitude: float | None = None
    """z (m) above the calm water line (None: not known, e.g. a state read from a log)."""
    vertical_speed: float | None = None
    """w (m/s): the UAV's own vertical speed."""
    attitude: tuple[float, float] = (0.0, 0.0)
    """(φ, θ) (rad) of the quadrotor; (0, 0) for the linear model."""
    wind: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """Wind velocity (m/s) over the last step."""

    def copy(self) -> UAVState:
        return UAVState(self.x_h.copy(), self.x_v.copy(), self.altitude, self.vertical_speed,
                        self.attitude, self.wind.copy())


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
        t = self.world.truth
        return UAVState(t.x_h, t.x_v, t.altitude, t.vertical_speed, t.attitude, t.wind)

    def step(self, command: np.ndarray) -> None:
        self.world.step(command)

    def measure(self) -> UAVMeasurement:
        return UAVMeasurement(*self.world.estimate())
