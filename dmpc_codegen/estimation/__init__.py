"""Estimation between the models and the problems: predicting what the agents cannot measure
ahead. Imports only numpy, scipy and the config.

deck (the USV's deck-motion predictor and the :class:`~.deck.DeckForecast` record it sends),
oscillators (the steady-state Kalman filter over a bank of damped harmonic oscillators),
spectrum (periodogram peak picking that identifies the bank's lines).
"""

from .deck import DeckForecast, DeckMeasurement, DeckPredictor, held_forecast

__all__ = ["DeckForecast", "DeckMeasurement", "DeckPredictor", "held_forecast"]
