"""One vehicle's measurement chain: fixes of its state vector ──► the estimate its agent gets."""

from __future__ import annotations

import numpy as np

from ..models import LinearModel, disturbance_matrix
from ..config.world import SensorParams
from .sensors import (DisturbanceKalmanFilter, FixSensor, KalmanFilter, LatestFix,
                      delivery_steps, white_acceleration_noise, whole_steps)

# (position, velocity) index pairs of each controller model's state.
AXES = {"h": [(0, 2), (1, 3)], "b": [(0, 2), (1, 3)], "v": [(0, 1)]}


def fix_sigma(name: str, params: SensorParams) -> np.ndarray:
    """σ per state of model ``name``: [h, h, vel, vel] horizontally, [vertical, vel] for 'v'."""
    horizontal, vertical = params.position_sigma_m
    speed = params.velocity_sigma_mps
    if name == "v":
        return np.array([vertical, speed])
    return np.array([horizontal, horizontal, speed, speed])


class StateEstimate:
    """Sensor + estimator for the state of one controller model (UAV h or v, or the USV)."""

    def __init__(self, model: LinearModel, params: SensorParams, initial: np.ndarray,
                 rng: np.random.Generator, first_step: int = 0):
        ts = model.sample_time
        period = 1 if params.rate_hz is None else whole_steps(1.0 / params.rate_hz, ts,
                                                              "rate_hz")
        latency = delivery_steps(params.latency_s, ts)
        sigma = fix_sigma(model.name, params)
        self.sensor = FixSensor(sigma, period, latency, rng)
        if params.estimator != "none":
            q = white_acceleration_noise(model, AXES[model.name], params.process_sigma_mps2)
            initial_cov = np.diag(np.maximum(sigma, 1e-6) ** 2)
            r = np.maximum(sigma, 1e-9)
            if params.estimator == "kalman":
                self.filter = KalmanFilter(model, q, r, initial, initial_cov, latency + period,
                                           first_step)
            else:
                self.filter = DisturbanceKalmanFilter(
                    model, q, r, initial, initial_cov, disturbance_matrix(model),
                    params.disturbance_sigma_mps2, latency + period, first_step)
        else:
            self.filter = LatestFix(initial)
        self.value = np.asarray(initial, dtype=float).copy()

    def observe(self, step: int, truth: np.ndarray) -> np.ndarray:
        """The estimate at ``step`` after this step's fixes (call once per step, in order)."""
        self.value = self.filter.estimate(step, self.sensor.observe(step, truth))
        return self.value

    def applied(self, step: int, command: np.ndarray) -> None:
        self.filter.applied(step, command)

    @property
    def covariance(self) -> np.ndarray | None:
        """The Kalman filter's P (None without a filter)."""
        return self.filter.P
