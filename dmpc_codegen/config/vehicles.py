"""Schema sections of the vehicles' models and bounds: ``uav:`` (with ``vertical:``), ``usv:``."""

from __future__ import annotations

from typing import Annotated

from pydantic import AfterValidator, Field

from .fields import ConfigModel, Range, Speed, Velocity, Weight, vector

Drag = Annotated[float, Range(ge=0, le=100.0)]
"""A linear drag coefficient k_d (1/s): 0 ≤ k_d ≤ 100."""
Acceleration = Annotated[float, Range(gt=0, le=100.0)]
"""An acceleration limit (m/s²): 0 < a ≤ 100."""


def _ordered(bounds: tuple[float, ...]) -> tuple[float, ...]:
    lower, upper = bounds
    if lower > upper:
        raise ValueError(f"lower bound {lower} is greater than upper bound {upper}")
    return bounds


class VerticalParams(ConfigModel):
    """UAV vertical model ż = w, ẇ = (k_w w_cmd − w)/τ_w and its landing constraints."""

    tau_w: Annotated[float, Range(gt=0, le=100.0)] = 0.4
    """τ_w (s): time constant of the vertical speed response to w_cmd."""
    k_w: Annotated[float, Range(gt=0, le=100.0)] = 1.0
    """k_w: steady-state gain from w_cmd to the vertical speed w."""
    speed_bounds: Annotated[vector(2, Velocity), AfterValidator(_ordered)] = (-1.0, 1.0)
    """[w_min, w_max] (m/s): bounds on the vertical speed w (soft) and on w_cmd (hard)."""
    k_l: Annotated[float, Range(ge=0, le=100.0)] = 0.2
    """k_l (1/s): touchdown constraint slope, −w ≤ k_l·h − w_min_land."""
    w_min_land: Velocity = -0.3
    """w_min_land (m/s): vertical speed allowed at touchdown (h = 0) is w ≥ w_min_land."""


class UAVParams(ConfigModel):
    """UAV horizontal model ṗ = v, v̇ = −k_d v + a* and its bounds."""

    drag: vector(2, Drag) = (0.1, 0.1)
    """[k_dx, k_dy] (1/s): linear drag of the horizontal velocity."""
    max_acceleration: Acceleration = 5.0
    """|a*| bound (m/s²) on each component of the commanded acceleration (hard)."""
    max_speed: Speed = 5.0
    """|v| bound (m/s) on each horizontal velocity component (soft, slack-penalized)."""
    vertical: VerticalParams = Field(default_factory=VerticalParams)
    """Vertical motion model and landing constraints."""


class USVParams(ConfigModel):
    """USV horizontal model ṗ = v, v̇ = −k_d v + a, bounds and secondary objective m_b."""

    drag: vector(2, Drag) = (0.5, 0.5)
    """[k_dx, k_dy] (1/s): linear drag of the boat's velocity."""
    max_acceleration: Acceleration = 3.0
    """|a| bound (m/s²) on each component of the boat's acceleration (hard)."""
    max_speed: Speed = 3.0
    """|v| bound (m/s) on each boat velocity component (soft, slack-penalized)."""
    desired_velocity: vector(2, Velocity) | None = None
    """[vx, vy] (m/s) tracked by the secondary objective m_b, or null to disable m_b."""
    desired_velocity_weight: Weight = 1000.0
    """Weight of m_b on (v − v_des) per component; unused when desired_velocity is null."""
