"""Estimation between the models and the problems: what the agents cannot measure directly,
from what they did measure (never the world's truth). Imports only numpy, scipy, the config and
the models.

deck (the USV's deck-motion predictor and the :class:`~.deck.DeckForecast` record it sends),
oscillators (the steady-state Kalman filter over a bank of damped harmonic oscillators),
spectrum (periodogram peak picking that identifies the bank's lines), disturbance (the
offset-free disturbance observer on a controller model).
"""

from .deck import DeckForecast, DeckMeasurement, DeckPredictor, held_forecast

__all__ = ["DeckForecast", "DeckMeasurement", "DeckPredictor", "held_forecast"]
