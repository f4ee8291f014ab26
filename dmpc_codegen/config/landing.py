"""Schema section ``landing:``: how the UAV treats the deck it lands on.

``deck: fixed`` is the paper (problem (2) plans the height above a pad that does not move);
``deck: predicted`` is a USV that predicts its pad's motion from its own deck sensor
(``world.sensors.deck``) with :mod:`dmpc_codegen.estimation.deck`. The predictor's settings
are here so that the same values serve simulation and the deployed USV agent.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import model_validator

from .fields import ConfigModel, Range, RuleError

Seconds = Annotated[float, Range(gt=0, le=600.0)]


class DeckPredictorParams(ConfigModel):
    """Kalman filter over a bank of damped harmonic oscillators per degree of freedom (pad
    heave, roll, pitch), frequencies re-identified from the periodogram of a recent window."""

    oscillators: Annotated[int, Range(ge=1, le=64)] = 32
    """Oscillators per degree of freedom: a comb of lines over the band of the window's
    periodogram (state 1 + 2·oscillators per DOF)."""
    window_s: Seconds = 60.0
    """Length (s) of the window of measurements the frequencies are identified from (its
    frequency resolution is 2π/window_s rad/s; WORLD.md: 30–60 s)."""
    reidentify_every_s: Seconds = 5.0
    """Period (s) of the re-identification, in measurement time."""
    warmup_s: Seconds = 20.0
    """Measurements (s) needed before the first identification; until then the forecast
    holds the latest measurement and says it has not converged."""
    process_noise_scale: Annotated[float, Range(gt=0, le=100.0)] = 1.0
    """Scales every oscillator's line half-width ζ_i (rad/s; a quarter of the comb's spacing)
    and with it its process noise q_i = 2 ζ_i P_i: above 1 the filter forgets faster."""
    bias_sigma: Annotated[float, Range(ge=0, le=10.0)] = 0.005
    """σ of the random walk of each degree of freedom's mean (unit/√s: m/√s for the pad
    height, rad/√s for roll and pitch)."""

    @model_validator(mode="after")
    def _warmup_fits_the_window(self) -> DeckPredictorParams:
        if self.warmup_s > self.window_s:
            raise RuleError("warmup_s", f"must be at most {{prefix}}window_s "
                            f"({self.window_s:g}), got {self.warmup_s:g}")
        return self


class LandingParams(ConfigModel):
    """The deck the UAV's problems plan against."""

    deck: Literal["fixed", "predicted"] = "fixed"
    """``fixed``: the paper, the pad does not move in the UAV's problems; ``predicted``: the
    USV predicts its pad's height, vertical speed and tilt and sends the forecast."""
    deck_predictor: DeckPredictorParams = DeckPredictorParams()
    """Settings of the USV's deck-motion predictor (used with ``deck: predicted``)."""
