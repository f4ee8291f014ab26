"""Agent commands ⇄ SET_POSITION_TARGET_LOCAL_NED, exactly as the paper's loops map them.

UAV: acceleration only (type_mask 3135). The horizontal a* goes as (afx, afy) in NED; the
vertical channel is the acceleration of the paper's vertical-speed loop
ẇ = (k_w w_cmd − w)/τ_w, sent as afz = −ẇ (NED, no g added), with w = −v_z(NED) the measured
climb rate. USV: velocity only (type_mask 3559, what ArduPilot Rover accepts in GUIDED and
PX4's rover offboard accepts too): the velocity the MPC plan reaches one step ahead,
v₁ = (A_b x̂_b + B_b a*)[2:4].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..roles import Role
from .frames import swap_enu_ned

UAV_ACCELERATION_MASK = Role.UAV.spec.setpoint_mask  # 3135
USV_VELOCITY_MASK = Role.USV.spec.setpoint_mask  # 3559


@dataclass(frozen=True)
class Setpoint:
    """The fields of one SET_POSITION_TARGET_LOCAL_NED (NED, SI units)."""

    type_mask: int
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    acceleration: tuple[float, float, float] = (0.0, 0.0, 0.0)


def uav_setpoint(command, climb_rate: float, tau_w: float, k_w: float) -> Setpoint:
    """[a_x, a_y, w_cmd] (ENU) and the measured climb rate w ──► an acceleration set-point."""
    a_x, a_y, w_cmd = (float(c) for c in command)
    w_dot = (k_w * w_cmd - climb_rate) / tau_w
    north, east = swap_enu_ned([a_x, a_y])
    return Setpoint(UAV_ACCELERATION_MASK, acceleration=(float(north), float(east), -w_dot))


def uav_command(setpoint: Setpoint, climb_rate: float, tau_w: float, k_w: float) -> np.ndarray:
    """The inverse of :func:`uav_setpoint`: what the simulated autopilot applies."""
    north, east, down = setpoint.acceleration
    a_x, a_y = swap_enu_ned([north, east])
    w_cmd = (climb_rate - down * tau_w) / k_w
    return np.array([a_x, a_y, w_cmd])


def usv_setpoint(velocity_enu) -> Setpoint:
    """The USV's next planned velocity [v_x, v_y] (ENU) ──► a velocity set-point."""
    north, east = swap_enu_ned(velocity_enu)
    return Setpoint(USV_VELOCITY_MASK, velocity=(float(north), float(east), 0.0))
