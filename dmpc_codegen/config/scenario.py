"""Schema sections of the scenario (they do not change the QPs): ``initial:``, ``comms:``."""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import AfterValidator, Field

from .fields import ConfigModel, Coordinate, Range, Velocity, sequence, vector

Seconds = Annotated[float, Range(ge=0, le=86_400.0)]
"""A time (s) within a day: 0 ≤ t ≤ 86400."""


def _height_nonnegative(position: tuple[float, ...]) -> tuple[float, ...]:
    if position[2] < 0:
        raise ValueError(f"height must be non-negative, got {position[2]}")
    return position


class UAVInitial(ConfigModel):
    """UAV initial state."""

    position: Annotated[vector(3, Coordinate), AfterValidator(_height_nonnegative)] = (
        0.0, 0.0, 7.0)
    """[x, y, z] (m), each |·| ≤ 1e4; z is the height above the deck."""
    velocity: vector(3, Velocity) = (0.0, 0.0, 0.0)
    """[vx, vy, vz] (m/s), each |·| ≤ 100."""


class USVInitial(ConfigModel):
    """USV initial state."""

    position: vector(2, Coordinate) = (-6.0, 6.0)
    """[x, y] (m), each |·| ≤ 1e4."""
    velocity: vector(2, Velocity) = (0.0, 0.0)
    """[vx, vy] (m/s), each |·| ≤ 100."""


class InitialParams(ConfigModel):
    """Initial states of both vehicles (the reference start by default)."""

    uav: UAVInitial = Field(default_factory=UAVInitial)
    """UAV initial position and velocity."""
    usv: USVInitial = Field(default_factory=USVInitial)
    """USV initial position and velocity."""

    def x_h(self) -> np.ndarray:
        """x_h[0] = [p_x, p_y, u, v] of the UAV."""
        return np.array(self.uav.position[:2] + self.uav.velocity[:2], dtype=float)

    def x_v(self) -> np.ndarray:
        """x_v[0] = [h, w] of the UAV."""
        return np.array([self.uav.position[2], self.uav.velocity[2]], dtype=float)

    def x_b(self) -> np.ndarray:
        """x_b[0] = [p_x, p_y, v_x, v_y] of the USV."""
        return np.array(self.usv.position + self.usv.velocity, dtype=float)


class Dropout(ConfigModel):
    """A communication break: nothing is delivered either way in [start_s, start_s+duration_s)."""

    start_s: Seconds
    """Start of the break (s since the start of the run)."""
    duration_s: Seconds
    """Length of the break (s)."""


class CommsParams(ConfigModel):
    """Link between the vehicles (both directions)."""

    dropouts: sequence(Dropout, 1000) = ()
    """Communication breaks (at most 1000)."""
    loss_probability: Annotated[float, Range(ge=0, le=1)] = 0.0
    """Probability that any single message is lost (Bernoulli, seeded)."""
    delay_steps: Annotated[int, Range(ge=0, le=1000)] = 0
    """Extra delay of every delivered message, in sample periods (at most 1000)."""
