"""The plant contract."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Plant(Protocol):
    """One vehicle's world: true state, a step of T_s under a held command, sensor readings."""

    NU: int
    """Command size."""
    sample_time: float
    """T_s: the duration of one :meth:`step`."""
    steps: int
    """Steps taken since the initial state (the plant's clock is ``steps · T_s``)."""

    @property
    def state(self):
        """The true state (a copy: changing it does not change the plant)."""

    def step(self, command: np.ndarray) -> None:
        """Advance one sample period with ``command`` held constant (zero-order hold)."""

    def exchanged_state(self) -> np.ndarray:
        """The true state the agents exchange: UAV x_h, USV x_b."""

    def measure(self):
        """What the vehicle's sensors read now, in the form its agent takes as measurement."""


HOLD_GAIN = 1.0
"""1/s: a holding vehicle (an autopilot's position hold, a simulated vehicle told to hold)
commands a = −k v; the UAV's w_cmd is 0 (it keeps its altitude)."""


def hold_acceleration(velocity: np.ndarray, max_acceleration: float) -> np.ndarray:
    """The hold's horizontal acceleration, a = −k v within ±``max_acceleration``."""
    return np.clip(-HOLD_GAIN * np.asarray(velocity, dtype=float), -max_acceleration,
                   max_acceleration)
