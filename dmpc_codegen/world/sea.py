"""The deck in waves: a JONSWAP sea realized as a sum of sinusoids → heave, roll, pitch.

Perez & Blanke's time-series method: component i has frequency ω_i drawn uniformly inside the
i-th of equal bins of the band [low, high]·ω_p (so the signal does not repeat), amplitude
ζ_i = √(2 S(ω_i) Δω) and a uniform random phase ε_i. A boat moving at speed U with heading ψ
meets a component travelling towards χ at the encounter frequency ω_e = ω − (ω² U / g) cos β,
β = χ − ψ (β = 0: following sea). The phase is evaluated with the signed ω_e, which is the same
sinusoid as |ω_e| with a mirrored phase where the boat overtakes the component.

A small USV is short against these waves, so heave follows the surface (RAO ≈ 1) and roll and
pitch follow the wave slope of the components in the band (assumption; the slope's size grows
with the band's upper edge). With wave number k_i = ω_i²/g and surface
η = Σ ζ_i cos(ω_e,i t + ε_i), the slope along the hull is −Σ ζ_i k_i cos β_i sin(…), across it
−Σ ζ_i k_i sin β_i sin(…) (rising towards the left). Pitch is positive bow-down and roll
positive lifting the left side, so θ_b = −slope along, φ_b = slope across, and the pad at the
lever arm r_pad = (x_p, y_p, z_p) is at z_pad = z_b + z_p − x_p θ_b + y_p φ_b (small angles).

The realization is a deterministic function of (parameters, speed, heading, generator), and
every quantity is a vectorized function of time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..models import GRAVITY
from ..config.world import SeaParams


def jonswap(omega: np.ndarray, hs: float, tp: float, gamma: float) -> np.ndarray:
    """S(ω) (m²·s/rad), DNV-RP-C205: α_γ (5/16) H_s² ω_p⁴ ω⁻⁵ e^{−1.25 (ω_p/ω)⁴} γ^r."""
    omega = np.asarray(omega, dtype=float)
    wp = 2 * np.pi / tp
    sigma = np.where(omega <= wp, 0.07, 0.09)
    r = np.exp(-((omega - wp) ** 2) / (2 * sigma**2 * wp**2))
    pm = 5 / 16 * hs**2 * wp**4 * omega**-5.0 * np.exp(-1.25 * (wp / omega) ** 4)
    return (1 - 0.287 * np.log(gamma)) * pm * gamma**r


@dataclass(frozen=True)
class DeckState:
    """Deck motion at the sampled times (arrays of the times' shape)."""

    heave: np.ndarray
    """z_b (m): heave of the boat's centre of motion."""
    roll: np.ndarray
    """φ_b (rad), positive lifting the left side."""
    pitch: np.ndarray
    """θ_b (rad), positive lowering the bow."""
    pad_height: np.ndarray
    """z_pad (m): height of the pad centre."""
    pad_vertical_speed: np.ndarray
    """ż_pad (m/s)."""

    @property
    def tilt(self) -> np.ndarray:
        """Pad tilt (rad) from the vertical: arccos(cos φ_b cos θ_b)."""
        return np.arccos(np.cos(self.roll) * np.cos(self.pitch))


class Sea:
    """One realized sea seen from a boat moving at ``speed`` (m/s) with ``heading`` (rad)."""

    def __init__(self, params: SeaParams, rng: np.random.Generator, speed: float = 0.0,
                 heading: float = 0.0):
        self.params = params
        n, wp = params.components, 2 * np.pi / params.peak_period_s
        edges = np.linspace(params.band[0] * wp, params.band[1] * wp, n + 1)
        width = np.diff(edges)
        self.omega = edges[:-1] + width * rng.uniform(size=n)
        """ω_i (rad/s): the components' wave frequencies."""
        self.phase = rng.uniform(0.0, 2 * np.pi, size=n)
        """ε_i (rad)."""
        hs = params.significant_wave_height_m
        self.amplitude = np.sqrt(2 * jonswap(self.omega, hs, params.peak_period_s,
                                             params.gamma) * width) if hs > 0 else np.zeros(n)
        """ζ_i (m)."""
        beta = np.deg2rad(params.direction_deg) - heading
        self.encounter = self.omega - self.omega**2 * speed / GRAVITY * np.cos(beta)
        """ω_e,i (rad/s), signed (negative: the boat overtakes the component)."""
        k = self.omega**2 / GRAVITY
        self._slope_along = -self.amplitude * k * np.cos(beta)
        self._slope_across = -self.amplitude * k * np.sin(beta)
        self._last: tuple[float, DeckState] | None = None

    @property
    def calm(self) -> bool:
        return self.params.significant_wave_height_m == 0.0

    def elevation(self, t) -> np.ndarray:
        """η(t) (m) at the boat's centre of motion."""
        arg = np.multiply.outer(np.asarray(t, dtype=float), self.encounter) + self.phase
        return np.cos(arg) @ self.amplitude

    def deck(self, t) -> DeckState:
        """Heave, roll, pitch and the pad's height and vertical speed at times ``t``."""
        p = self.params
        t = np.asarray(t, dtype=float)
        arg = np.multiply.outer(t, self.encounter) + self.phase
        cos, sin = np.cos(arg), np.sin(arg)
        heave = p.heave_gain * (cos @ self.amplitude)
        heave_rate = -p.heave_gain * (sin @ (self.amplitude * self.encounter))
        # slope(t) = c·sin(arg): along the hull → −pitch, across it → roll.
        pitch = -p.pitch_gain * (sin @ self._slope_along)
        pitch_rate = -p.pitch_gain * (cos @ (self._slope_along * self.encounter))
        roll = p.roll_gain * (sin @ self._slope_across)
        roll_rate = p.roll_gain * (cos @ (self._slope_across * self.encounter))
        return DeckState(heave, roll, pitch, *pad_motion(p.pad_lever_arm_m, heave, heave_rate,
                                                         roll, roll_rate, pitch, pitch_rate))

    def deck_at(self, t: float) -> DeckState:
        """:meth:`deck` at one time, the last one kept: a step asks for its deck several
        times (the UAV's view, its truth, the row). Calm water is still: one evaluation."""
        t = 0.0 if self.calm else float(t)
        if self._last is None or self._last[0] != t:
            self._last = (t, self.deck(t))
        return self._last[1]

    def pad_offset(self, heading: float) -> np.ndarray:
        """Horizontal world-frame offset (m) of the pad centre from the centre of motion."""
        x_p, y_p, _ = self.params.pad_lever_arm_m
        c, s = np.cos(heading), np.sin(heading)
        return np.array([c * x_p - s * y_p, s * x_p + c * y_p])


def pad_motion(lever_arm, heave, heave_rate, roll, roll_rate, pitch, pitch_rate):
    """(z_pad, ż_pad) of the pad at ``lever_arm`` (x_p, y_p, z_p; body x forward, y left, z up)
    from the centre of motion's heave, roll φ and pitch θ (bow-down) and their rates, small
    angles: z_pad = z_b + z_p − x_p θ + y_p φ."""
    x_p, y_p, z_p = lever_arm
    return (heave + z_p - x_p * pitch + y_p * roll,
            heave_rate - x_p * pitch_rate + y_p * roll_rate)


def boat_course(desired_velocity) -> tuple[float, float]:
    """(U, ψ): the speed and heading fixed for a run, from ``usv.desired_velocity`` (at rest
    with heading +x when it is null)."""
    if desired_velocity is None:
        return 0.0, 0.0
    vx, vy = desired_velocity
    return float(np.hypot(vx, vy)), float(np.arctan2(vy, vx))
