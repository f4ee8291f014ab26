"""An agent's estimate of its own vehicle's disturbance (``estimation.disturbance: on``).

The UAV agent estimates an acceleration on its horizontal (h) and vertical (v) models, the
USV agent one on its model (b), each with :class:`DisturbanceObserver` on the measured
state and the command its vehicle really applied (reported by the turn through
``applied``). The estimates enter the problems' θ field ``disturbance``; off, every method
is a no-op and θ stays the paper's.
"""

from __future__ import annotations

import numpy as np

from ..config import Config
from ..estimation.disturbance import DisturbanceObserver
from ..models import model_for

INPUTS = {"h": slice(0, 2), "v": slice(2, 3), "b": slice(0, 2)}
"""Which entries of the agent's command drive each model."""


class OwnDisturbance:
    """d̂ of the models ``names`` ('h', 'v' for the UAV; 'b' for the USV)."""

    def __init__(self, config: Config, names: tuple[str, ...]):
        self.on = config.estimation.disturbance == "on"
        sigma = config.estimation.disturbance_sigma_mps2
        self.observers = ({n: DisturbanceObserver(model_for(n, config), sigma) for n in names}
                          if self.on else {})
        self.value = {n: np.zeros(2 if n != "v" else 1) for n in names}

    def update(self, states: dict[str, np.ndarray]) -> None:
        """This step's measured states, by model name."""
        for name, observer in self.observers.items():
            self.value[name] = observer.update(states[name])

    def applied(self, command: np.ndarray) -> None:
        """The command the vehicle applied over this step."""
        for name, observer in self.observers.items():
            observer.applied(np.asarray(command, float)[INPUTS[name]])

    def theta(self, *names: str) -> dict:
        """``{"disturbance": d̂ of names, concatenated}``, or {} when off."""
        if not self.on:
            return {}
        return {"disturbance": np.concatenate([self.value[n] for n in names])}

    def info(self) -> dict:
        """Per-step diagnostics: d̂ per model (empty when off)."""
        return {f"disturbance_{n}": v.copy() for n, v in self.value.items()} if self.on else {}
