"""Where the UAV, the USV and the pad are in a time-series row: poses in the world frame.

World frame ``world``: x, y horizontal, z up (the models' frame). ``usv`` is the boat's centre
of motion (x forward along its heading, y left, z up; heave, roll, pitch from the deck
columns when the run has them), ``pad`` the landing pad at the lever arm r_pad in ``usv``,
``uav`` the UAV body. Without deck columns (the calm world) the deck is the plane z = 0 and
the UAV's height above the pad is its altitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

DECK_COLUMNS = ("deck_heave", "deck_roll", "deck_pitch")
"""Optional row columns: z_b (m), φ_b (rad), θ_b (rad) of the boat in waves."""
PAD_Z_COLUMN = "pad_z"
"""Optional row column: the pad's height z_pad (m) in the world frame."""
UAV_ALTITUDE_COLUMN = "uav_z"
"""Optional row column: the UAV's altitude z (m) above the calm water line."""
UAV_ATTITUDE_COLUMNS = ("uav_roll", "uav_pitch")
"""Optional row columns: the UAV's true roll φ and pitch θ (rad), from a rigid-body plant."""
MIN_HEADING_SPEED = 0.05
"""m/s; below it the boat's heading (from its velocity) is held."""


@dataclass(frozen=True)
class Pose:
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]
    """Quaternion (x, y, z, w)."""


def quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of R = R_z(ψ) R_y(θ) R_x(φ) (right-handed: +roll lifts the left side)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def value(row: dict, key: str, default: float = 0.0) -> float:
    """A row's number, ``default`` where the column is absent or empty (NaN)."""
    v = row.get(key)
    return default if v is None or v != v else float(v)


def pad_height(row: dict) -> float:
    """z_pad (m): the deck's height under the UAV; 0 in calm water."""
    return value(row, PAD_Z_COLUMN, value(row, "deck_heave"))


def uav_pose(row: dict) -> Pose:
    """The UAV at its altitude (recorded, or its height above the pad + the pad's height),
    level unless the run records its attitude."""
    z = value(row, UAV_ALTITUDE_COLUMN, value(row, "uav_h") + pad_height(row))
    roll, pitch = (value(row, c) for c in UAV_ATTITUDE_COLUMNS)
    return Pose((value(row, "uav_x"), value(row, "uav_y"), z), quaternion(roll, pitch, 0.0))


class Heading:
    """The boat's heading ψ from its velocity (the model has no yaw), held when it is slow."""

    def __init__(self):
        self.psi = 0.0

    def __call__(self, row: dict) -> float:
        vx, vy = value(row, "usv_vx"), value(row, "usv_vy")
        if math.hypot(vx, vy) >= MIN_HEADING_SPEED:
            self.psi = math.atan2(vy, vx)
        return self.psi


def usv_pose(row: dict, heading: float) -> Pose:
    heave, roll, pitch = (value(row, c) for c in DECK_COLUMNS)
    return Pose((value(row, "usv_x"), value(row, "usv_y"), heave),
                quaternion(roll, pitch, heading))


def pad_pose(lever_arm) -> Pose:
    """The pad in the boat frame: fixed at the lever arm r_pad, tilting with the boat."""
    return Pose(tuple(float(v) for v in lever_arm), (0.0, 0.0, 0.0, 1.0))


def pad_lever_arm(config) -> tuple[float, float, float]:
    """r_pad from the config's world section when it has one; the boat's origin otherwise."""
    arm = getattr(getattr(getattr(config, "world", None), "sea", None), "pad_lever_arm_m", None)
    return tuple(float(v) for v in arm) if arm is not None else (0.0, 0.0, 0.0)

