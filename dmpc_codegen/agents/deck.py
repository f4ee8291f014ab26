"""The predicted deck in the agents (``landing.deck: predicted``); with ``fixed`` a no-op.

USV: :class:`OwnDeck` feeds the deck samples of its measurement record to a
:class:`~dmpc_codegen.estimation.deck.DeckPredictor` and attaches the current forecast to
every message it sends. The forecast runs ``FORECAST_MAX_AGE_S`` (plus, in the cascade, one
outer period) beyond the plan horizon: the UAV uses a forecast up to that old, and the
cascade's outer problems start c steps after they are submitted, so their last entries are
still predicted, not the final entry repeated.

UAV: :class:`ReceivedDeck` keeps the newest forecast received and times the touchdown with
:class:`~.touchdown_window.TouchdownTiming`, once per step (:meth:`ReceivedDeck.update`);
:meth:`ReceivedDeck.theta` gives the deck θ fields of any vertical problem from any start
step (problem (2), the cascade's outer and inner problems, the stale-plan guard's).
"""

from __future__ import annotations

import numpy as np

from ..config import Config
from ..estimation.deck import DeckForecast, DeckPredictor
from ..measurement import deck_samples
from ..problems.deck import deck_predicted
from .touchdown_window import FORECAST_MAX_AGE_S, TouchdownTiming

DECK_THETA = "deck_theta"
"""StepOutput.info key: the UAV's deck θ fields over the plan horizon from this step (what
the stale-plan guard's vertical solve takes)."""

DECK_ROW_FIELDS = ("deck_floor", "deck_pad_z")
"""StepOutput.info keys that are also row columns (:mod:`dmpc_codegen.record.columns`)."""


def forecast_horizon(config: Config, algorithm: str) -> int:
    """Entries − 1 of the USV's forecast: the plan horizon, the forecast's usable age and, in
    the cascade, one outer period."""
    extra = int(np.ceil(FORECAST_MAX_AGE_S / config.sample_time))
    if algorithm == "cascade":
        extra += config.outer_period
    return config.plan_horizon(algorithm) + extra


class OwnDeck:
    """The USV's deck predictor; :meth:`forecast` is None with ``landing.deck: fixed``."""

    def __init__(self, config: Config, algorithm: str):
        self.on = deck_predicted(config)
        self.sample_time = config.sample_time
        self.horizon = forecast_horizon(config, algorithm)
        self.predictor = (DeckPredictor(config.landing.deck_predictor, config.world.sensors.deck)
                          if self.on else None)

    def ingest(self, samples) -> None:
        """Deck samples delivered before step 0 (a deployed USV's history): the predictor
        takes them now, so that step 0 costs a normal step."""
        if self.on:
            self.predictor.update(samples)

    def update(self, step: int, measured) -> DeckForecast | None:
        """Take this step's deck samples; the forecast from ``step`` (None: off, or no
        sample yet)."""
        if not self.on:
            return None
        self.predictor.update(deck_samples(measured))
        return self.predictor.forecast(step, step * self.sample_time, self.horizon,
                                       self.sample_time)


class ReceivedDeck:
    """The UAV's newest deck forecast and its touchdown timing (no-ops when off)."""

    def __init__(self, config: Config, lag_steps: int = 0, period_steps: int = 1):
        self.on = deck_predicted(config)
        self.config = config
        self.forecast: DeckForecast | None = None
        self.timing = TouchdownTiming(config, lag_steps, period_steps)

    def receive(self, inbox: list) -> None:
        """Keep the newest forecast of the messages in ``inbox``."""
        for message in inbox:
            forecast = getattr(message, "deck", None)
            if forecast is not None and (self.forecast is None
                                         or forecast.valid_from_step >= self.forecast.valid_from_step):
                self.forecast = forecast

    def update(self, step: int, height: float, d_now: float) -> None:
        """This step's timing decision (commit, go-around), from the measured height above
        the pad and the horizontal distance to the USV now."""
        if self.on:
            self.timing.update(step, height, d_now, self.forecast)

    def own_vertical(self, step: int, x_v: np.ndarray) -> np.ndarray:
        """The UAV's own vertical state [z, w] from its measured [h, ḣ] above the pad: plus
        the newest usable forecast's pad height and speed at ``step`` (``x_v`` itself without
        ``landing.observe_own_vertical`` or a usable forecast). The disturbance observer takes
        this: on [h, ḣ] the paper's model reads the pad's acceleration as a disturbance on the
        UAV, which the problems, already planning relative to the predicted pad, count twice
        (measured: a sea-state-3 UAV hovered 5–10 cm over the deck for 1.5 s until it had
        tilted to 10.4°; with this, or without the estimate, it landed)."""
        x_v = np.asarray(x_v, dtype=float)
        if not self.on or not self.config.landing.observe_own_vertical:
            return x_v
        pad = self.timing.pad_now(step, self.forecast)
        return x_v if pad is None else x_v + pad

    def theta(self, start: int, length: int) -> dict:
        """The deck θ fields over ``length`` entries from step ``start`` ({} when off)."""
        if not self.on:
            return {}
        return self.timing.fields(start, self.forecast, length)

    def info(self, step: int, horizon: int) -> dict:
        """Per-step diagnostics: the θ the guard needs, the floor, the forecast pad now."""
        if not self.on:
            return {}
        theta = self.theta(step, horizon + 1)
        return {DECK_THETA: theta, "deck_floor": float(theta["floor"][0]),
                "deck_pad_z": float(theta["pad"][0, 0])}

    def counters(self) -> dict:
        if not self.on:
            return {}
        c = self.timing.counters
        return {"go_arounds": c.go_arounds, "deck_wait_steps": c.wait_steps,
                "deck_commits": c.commits}
