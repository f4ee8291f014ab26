"""safety.distance_backoff_m: problems (2) and (4) plan with d̄ + δ, so the safety region
holds for a true distance up to δ beyond the predicted one."""

from __future__ import annotations

import numpy as np
import pytest

from dmpc_codegen.agents.distributed import vertical_theta
from dmpc_codegen.backends import make_solver
from dmpc_codegen.config import load_config
from dmpc_codegen.errors import ConfigError
from dmpc_codegen.problems import build_problem
from dmpc_codegen.safety import distances_to_plan_with, min_height

PAPER = load_config("configs/paper.yaml")


def test_distance_backoff_must_leave_a_landing_disc():
    with pytest.raises(ConfigError, match=r"^safety\.distance_backoff_m: must be less than "
                                          r"safety\.d_l \(1\.0\), got 1\.0$"):
        PAPER.with_overrides({"safety.distance_backoff_m": 1.0})


def test_no_distance_backoff_leaves_the_predicted_distances_untouched():
    d = np.linspace(3.0, 0.2, 7)
    assert distances_to_plan_with(d, True, PAPER.safety) is d
    shifted = distances_to_plan_with(d, True, PAPER.with_overrides(
        {"safety.distance_backoff_m": 0.25}).safety)
    np.testing.assert_allclose(shifted, d + 0.25, rtol=0, atol=0)
    # May not descend: still at least d_s, the back-off on top where it is larger.
    held = distances_to_plan_with(d, False, PAPER.with_overrides(
        {"safety.distance_backoff_m": 0.25}).safety)
    np.testing.assert_allclose(held, np.maximum(d + 0.25, PAPER.safety.d_s))


def _vertical_plan(config, N=40):
    """Problem (2) from h = h_s, at rest, while the predicted distance closes from 2.1 m at
    0.15 m/s: slower than the UAV may descend (the ramp falls 0.6 m/s), so the plan rides
    the region's ramp down."""
    qp = build_problem("vertical", config, horizon=N)
    solver = make_solver("python", qp, config.solver)
    d = 2.1 - 0.15 * np.arange(N + 1) * config.sample_time
    x_h = np.zeros((N + 1, 4))
    x_h[:, 0] = d
    theta = vertical_theta(config, np.array([config.safety.h_s, 0.0]), x_h, np.zeros((N + 1, 4)))
    plan = qp.unpack(solver.solve(qp.pack_theta(**theta)).z)
    return d, plan["x"][:, 0]


@pytest.mark.parametrize("delta", [0.1, 0.3])
def test_vertical_plan_is_safe_for_any_true_distance_within_the_backoff(delta):
    """Against the region itself: every planned height stays above h_min(d̄ + e) for every
    error 0 ≤ e ≤ δ (h_min grows with d, so e = δ is the worst); without the back-off the
    same plan rides the ramp of d̄ and is unsafe against d̄ + δ."""
    config = PAPER.with_overrides({"safety.distance_backoff_m": delta})
    d, h = _vertical_plan(config)
    tolerance = 1e-3  # the solver's grazing; the plan's own back-off is 0.1 m
    assert np.all(h >= min_height(d + delta, config.safety) - tolerance)
    d0, h0 = _vertical_plan(PAPER)
    assert np.min(h0 - min_height(d0 + delta, PAPER.safety)) < -2 * delta
