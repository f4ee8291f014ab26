"""world.sensors.estimator: kalman_disturbance — the navigation filter that does not lag a
constant disturbance across the fixes' latency."""

from __future__ import annotations

import numpy as np
import pytest

from dmpc_codegen.config import config_from_dict
from dmpc_codegen.models import disturbance_matrix, uav_horizontal
from dmpc_codegen.world.estimation import StateEstimate
from dmpc_codegen.world.streams import world_rng

CONFIG = config_from_dict({})


def _steady_error(estimator: str, push: np.ndarray, steps: int = 400) -> float:
    """Largest |x̂ − x| over the last 100 steps: the controller's own model plus a constant
    acceleration ``push`` (a wind on the drag), noise-free fixes at 10 Hz, 0.1 s late."""
    sensors = config_from_dict({"world": {"sensors": {
        "estimator": estimator, "rate_hz": 10.0, "latency_s": 0.1}}}).world.sensors
    model = uav_horizontal(CONFIG)
    E = disturbance_matrix(model)
    sensor = StateEstimate(model, sensors, np.zeros(4), world_rng(0, "sensors.uav"))
    rng, x, errors = np.random.default_rng(5), np.zeros(4), []
    for step in range(steps):
        errors.append(np.abs(sensor.observe(step, x) - x).max())
        u = rng.uniform(-1, 1, 2)
        sensor.applied(step, u)
        x = model.A @ x + model.B @ u + E @ push
    return max(errors[-100:])


def test_the_plain_filter_lags_a_constant_disturbance_and_the_augmented_one_does_not():
    push = np.array([1.2, -0.7])  # 12 m/s and 7 m/s of wind on k_d = 0.1
    assert _steady_error("kalman", push) > 0.01
    assert _steady_error("kalman_disturbance", push) < 1e-6


def test_without_a_disturbance_both_filters_are_exact():
    assert _steady_error("kalman", np.zeros(2)) < 1e-9
    assert _steady_error("kalman_disturbance", np.zeros(2)) < 1e-9


def test_unknown_estimator_names_the_key():
    from dmpc_codegen.errors import ConfigError

    with pytest.raises(ConfigError, match=r"^world\.sensors\.estimator: must be one of none, "
                                          r"kalman, kalman_disturbance, got 'imu'"):
        config_from_dict({"world": {"sensors": {"estimator": "imu"}}})
