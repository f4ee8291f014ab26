"""Timing the touchdown on a moving deck (``landing.deck: predicted``), on the UAV.

Problem (2) measures the height to the predicted pad, so the touchdown row already limits the
closing speed to ≈ |w_min_land| at contact — if the forecast is right. What remains is when to
go: the UAV holds the decision height h_dec above the heaving pad (θ ``floor``) until the
USV's forecast shows a window at the predicted contact — the forecast's closing-speed error
and the pad tilt there, each with κ times its 1-σ band, within the limits — then commits
(floor 0). Each step it re-checks the window at the contact time predicted from its current
height; if the window has closed and it is still above ``abort_below_m``, it climbs back to
h_dec: a go-around. Waiting is bounded: after ``max_wait_s`` over the pad the wider ``late_*``
limits apply. Without a fresh, converged forecast it never goes below h_dec.

Contact time: the descent the touchdown row allows, ḣ = −(k_l h − w_min_land), reaches
h = 0 after t_c = ln(1 − k_l h / w_min_land) / k_l (t_c = −h / w_min_land when k_l = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import Config

FORECAST_MAX_AGE_S = 1.0
"""A forecast older than this (its entry 0 this long ago) is not used to commit."""
SETTLED_M = 0.25
"""The UAV commits only within this of h_dec (it has reached the decision height)."""


def contact_time(h: float, config: Config) -> float:
    """t_c (s): the descent the touchdown row allows from height ``h`` to the pad."""
    v = config.uav.vertical
    h = max(float(h), 0.0)
    if v.k_l == 0:
        return h / -v.w_min_land
    return float(np.log1p(-v.k_l * h / v.w_min_land) / v.k_l)


@dataclass
class TimingCounters:
    go_arounds: int = 0
    wait_steps: int = 0
    """Steps spent over the pad (d < d_l) without having committed."""
    commits: int = 0


class TouchdownTiming:
    """θ ``pad``, ``pad_margin`` and ``floor`` of the vertical problems, step by step."""

    def __init__(self, config: Config):
        self.config, self.landing = config, config.landing
        self.committed = False
        self.counters = TimingCounters()

    def theta(self, step: int, h: float, d_now: float, forecast, length: int) -> dict:
        """The deck θ fields over ``length`` entries from ``step``; ``forecast`` may be None."""
        usable = self._usable(step, forecast)
        pad, sigma = self._pad(step, forecast, length) if usable else (np.zeros((length, 2)),
                                                                       np.zeros(length))
        over_pad = d_now < self.config.safety.d_l
        self.counters.wait_steps += over_pad and not self.committed
        window = usable and over_pad and self._window(step, h, forecast)
        if self.committed and not window and h > self.landing.abort_below_m:
            self.committed = False
            self.counters.go_arounds += 1
        elif not self.committed and window and h <= self.landing.decision_height_m + SETTLED_M:
            self.committed = True
            self.counters.commits += 1
        floor = 0.0 if self.committed else self.landing.decision_height_m
        return {"pad": pad, "pad_margin": self.landing.band_sigmas * sigma,
                "floor": np.full(length, floor)}

    def _usable(self, step: int, forecast) -> bool:
        if forecast is None or not forecast.converged:
            return False
        return (step - forecast.valid_from_step) * self.config.sample_time <= FORECAST_MAX_AGE_S

    def _entries(self, step: int, forecast, length: int) -> np.ndarray:
        """Indices of the forecast's entries for steps step … step + length − 1 (the last one
        repeated past its end)."""
        j = step - forecast.valid_from_step
        return np.minimum(np.arange(j, j + length), len(forecast.height) - 1)

    def _pad(self, step: int, forecast, length: int):
        k = self._entries(step, forecast, length)
        pad = np.column_stack([forecast.height[k], forecast.vertical_speed[k]])
        return pad, np.asarray(forecast.sigma_height)[k]

    def _limits(self) -> tuple[float, float]:
        late = self.counters.wait_steps * self.config.sample_time > self.landing.max_wait_s
        if late:
            return self.landing.late_closing_speed_mps, self.landing.late_tilt_deg
        return self.landing.max_closing_speed_mps, self.landing.max_tilt_deg

    def _window(self, step: int, h: float, forecast) -> bool:
        """The forecast at the predicted contact: closing speed and tilt within limits."""
        ahead = int(round(contact_time(h, self.config) / self.config.sample_time))
        k = self._entries(step + ahead, forecast, 1)[0]
        kappa = self.landing.band_sigmas
        closing = -self.config.uav.vertical.w_min_land + kappa * forecast.sigma_vertical_speed[k]
        tilt = forecast.tilt_deg[k] + kappa * forecast.sigma_tilt_deg[k]
        max_closing, max_tilt = self._limits()
        return bool(closing <= max_closing and tilt <= max_tilt)
