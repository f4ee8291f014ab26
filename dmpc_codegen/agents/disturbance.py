"""An agent's estimate of its own vehicle's disturbance (``estimation.disturbance: on``).

The UAV agent estimates an acceleration on its horizontal (h) and vertical (v) models, the
USV agent one on its model (b), each with :class:`DisturbanceObserver` on the measured
state and the command its vehicle really applied (reported by the turn through
``applied``). The estimates enter the problems' θ field ``disturbance``; off, every method
is a no-op and θ stays the paper's.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from ..config import Config
from ..estimation.disturbance import DisturbanceObserver
from ..models import VELOCITY_STATES, disturbance_matrix, model_for

INPUTS = {"h": slice(0, 2), "v": slice(2, 3), "b": slice(0, 2)}
"""Which entries of the agent's command drive each model."""


class OwnDisturbance:
    """d̂ of the models ``names`` ('h', 'v' for the UAV; 'b' for the USV)."""

    def __init__(self, config: Config, names: tuple[str, ...]):
        self.on = config.estimation.disturbance == "on"
        sigma = config.estimation.disturbance_sigma_mps2
        self.observers = ({n: DisturbanceObserver(model_for(n, config), sigma) for n in names}
                          if self.on else {})
        self.value = {n: np.zeros(len(VELOCITY_STATES[n])) for n in names}
        self._drag = np.asarray(config.uav.drag, dtype=float)
        # |ŵ| of the last max_wind_hold_s (and this step): what the wind limit compares (kept
        # only with a limit: without one nothing reads it).
        self._limited = config.safety.max_wind_mps is not None
        self._winds = deque(maxlen=int(round(config.safety.max_wind_hold_s
                                             / config.sample_time)) + 1)

    def update(self, states: dict[str, np.ndarray]) -> None:
        """This step's measured states, by model name."""
        for name, observer in self.observers.items():
            self.value[name] = observer.update(states[name])
        if self._limited:
            self._winds.append(self.wind_speed())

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

    def wind_speed(self) -> float:
        """|ŵ| (m/s): the wind that explains d̂_h through the UAV's drag, d̂ = k_d ŵ (0 when
        off)."""
        if not self.on or "h" not in self.value:
            return 0.0
        return float(np.hypot(*(self.value["h"] / self._drag)))

    def recent_wind_speed(self) -> float:
        """The largest |ŵ| (m/s) of the last ``safety.max_wind_hold_s`` (0 when off). Until
        there are that many estimates the wind has not been seen within the limit that long:
        infinite (the observer starts from d̂ = 0, so its first estimates under-read a wind)."""
        if len(self._winds) < self._winds.maxlen > 1:
            return float("inf")
        return max(self._winds, default=0.0)


class RemoteDisturbance:
    """d̂_b of the USV, estimated on the centralized UAV: from each USV state it receives and
    the inputs it sent for the steps in between (what the USV applies, as the UAV's
    prediction of x_b assumes). Off: always 0 and no θ change."""

    def __init__(self, config: Config):
        self.on = config.estimation.disturbance == "on"
        self.model = model_for("b", config)
        self.observer = (DisturbanceObserver(self.model, config.estimation.disturbance_sigma_mps2)
                         if self.on else None)
        self.value = np.zeros(len(VELOCITY_STATES["b"]))
        self._step: int | None = None

    def received(self, step: int, state: np.ndarray, inputs: dict[int, np.ndarray]) -> None:
        """The USV's state at ``step``; ``inputs``: u_b sent for each step it applied it."""
        if self.observer is None or (self._step is not None and step <= self._step):
            return  # off, or a state already corrected with
        if self._step is not None:
            sent = [inputs.get(i, np.zeros(2)) for i in range(self._step, step)]
            for u in sent[:-1]:  # steps whose state did not arrive
                self.observer.predict(u)
            if sent:
                self.observer.applied(sent[-1])
        self.value, self._step = self.observer.update(state), step

    def push(self) -> np.ndarray:
        """E d̂_b: what the estimate adds to one step of the USV's model."""
        return disturbance_matrix(self.model) @ self.value

    def info(self) -> dict:
        return {"disturbance_b": self.value.copy()} if self.on else {}


def may_descend(config: Config, usv_heard: bool, disturbance: OwnDisturbance) -> bool:
    """Whether problems (2) and (4) may plan a descent: the USV has been heard when
    ``safety.require_usv_plan`` asks for it, and the estimated wind has been within
    ``safety.max_wind_mps`` for the last ``safety.max_wind_hold_s``."""
    safety = config.safety
    if safety.require_usv_plan and not usv_heard:
        return False
    return safety.max_wind_mps is None or disturbance.recent_wind_speed() <= safety.max_wind_mps
