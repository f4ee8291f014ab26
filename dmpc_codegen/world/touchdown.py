"""Touchdown on the moving pad: landed, or what it was instead."""

from __future__ import annotations

from dataclasses import dataclass

from ..config.world import TouchdownParams

OUTCOMES = ("landed", "off_pad", "hard_landing", "tilted_deck")


@dataclass(frozen=True)
class Touchdown:
    """The state at the moment the UAV reached the pad surface."""

    distance_m: float
    """d: horizontal distance from the pad centre."""
    relative_speed_mps: float
    """Closing speed ż_pad − w (positive: UAV and pad approaching)."""
    pad_tilt_deg: float
    """Pad tilt from the horizontal."""
    heave_m: float
    """Pad height z_pad at touchdown."""


def classify(touchdown: Touchdown, d_l: float, limits: TouchdownParams) -> str:
    """``landed`` when within d_l of the pad centre with the closing speed and tilt within
    their limits; otherwise the first limit broken: ``off_pad``, ``hard_landing``,
    ``tilted_deck``."""
    if touchdown.distance_m >= d_l:
        return "off_pad"
    if touchdown.relative_speed_mps > limits.max_relative_speed_mps:
        return "hard_landing"
    if touchdown.pad_tilt_deg > limits.max_pad_tilt_deg:
        return "tilted_deck"
    return "landed"
