"""The plant contract."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Plant(Protocol):
    """One vehicle's world: true state, a step of T_s under a held command, sensor readings."""

    sample_time: float
    """T_s: the duration of one :meth:`step`."""
    steps: int
    """Steps taken since the initial state (the plant's clock is ``steps · T_s``)."""

    @property
    def state(self):
        """The true state (a copy: changing it does not change the plant)."""

    def step(self, command: np.ndarray) -> None:
        """Advance one sample period with ``command`` held constant (zero-order hold)."""

    def measure(self):
        """What the vehicle's sensors read now, in the form its agent takes as measurement."""
