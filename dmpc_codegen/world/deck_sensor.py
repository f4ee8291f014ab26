"""The USV's sensor of its own deck: noisy, late samples of the pad's motion (RTK + IMU/AHRS).

Sample j is taken at t_j = j / rate_hz on the sensor's own clock, from t = −``history_s`` on —
pad height and vertical speed, roll and pitch from the sea model plus Gaussian noise of ``world.sensors.deck`` σ —
and delivered by :meth:`DeckSensor.read` at the first query time at or after t_j + latency_s.
Neither the period nor the latency needs to be a whole number of control steps. The noise
comes from its own stream (``sensors.deck``), drawn in sample order, so the samples are the
same whatever the query times and the other sensors' streams are untouched; noise-free
samples are the sea's values bit for bit. Only the USV reads this sensor.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ..config.world import DeckSensorParams, WorldParams
from ..estimation.deck import DeckMeasurement
from .streams import world_rng
from .vehicles import run_sea, world_seed

ARRIVAL_TOLERANCE_S = 1e-9
"""A sample due at t_j + latency is delivered by a query at that time despite rounding."""


class DeckSource(Protocol):
    """What the sensor samples: the sea's :meth:`~.sea.Sea.deck` (vectorized in time)."""

    def deck(self, t): ...


class DeckSensor:
    """Samples of the pad from ``source`` at ``params.rate_hz``, ``params.latency_s`` late."""

    def __init__(self, params: DeckSensorParams, source: DeckSource, rng: np.random.Generator):
        self.params, self.source, self.rng = params, source, rng
        self.period = 1.0 / params.rate_hz
        attitude = np.deg2rad(params.attitude_sigma_deg)
        self.sigma = np.array([params.heave_sigma_m, params.vertical_speed_sigma_mps,
                               attitude, attitude])
        self._next = -int(np.floor(params.history_s * params.rate_hz + ARRIVAL_TOLERANCE_S))
        """Index of the next sample to deliver."""

    def read(self, time: float, limit: int | None = None) -> list[DeckMeasurement]:
        """The samples that arrived by ``time`` (s) and were not delivered before, oldest first
        (the oldest ``limit`` of them: the rest stay due)."""
        last = int(np.floor((time - self.params.latency_s + ARRIVAL_TOLERANCE_S) / self.period))
        if limit is not None:
            last = min(last, self._next + limit - 1)
        if last < self._next:
            return []
        samples = [self._sample(j * self.period) for j in range(self._next, last + 1)]
        self._next = last + 1
        return samples

    def _sample(self, t: float) -> DeckMeasurement:
        # One time per evaluation: a batch would round differently with its size (BLAS), and
        # a sample must not depend on when it is read.
        deck = self.source.deck(t)
        values = np.array([deck.pad_height, deck.pad_vertical_speed, deck.roll, deck.pitch],
                          dtype=float)
        if self.sigma.any():  # noise-free samples are the sea's values, bit for bit
            values += self.sigma * self.rng.standard_normal(values.size)
        return DeckMeasurement(t, *map(float, values))

def run_deck_sensor(config, world: WorldParams) -> DeckSensor:
    """The run's deck sensor: the run's sea, the ``sensors.deck`` stream of the world seed."""
    sea, _ = run_sea(config, world)
    return DeckSensor(world.sensors.deck, sea,
                      world_rng(world_seed(config, world), "sensors.deck"))
