"""The predicted deck in problems (2) and (4, σ = v): heights to the moving pad."""

from __future__ import annotations

import numpy as np
import pytest

from dmpc_codegen.backends import make_solver
from dmpc_codegen.codegen.manifest import qp_fingerprint
from dmpc_codegen.config import load_config
from dmpc_codegen.models import disturbance_matrix, uav_vertical
from dmpc_codegen.problems import build_problem

PAPER = load_config("configs/paper.yaml")
DECK = PAPER.with_overrides({"landing.deck": "predicted"})
N = 40


def heave(N, dt, amplitude=0.6, period=5.0):
    t = np.arange(N + 1) * dt
    w = 2 * np.pi / period
    return np.column_stack([amplitude * np.sin(w * t) + 3.0, amplitude * w * np.cos(w * t)])


def test_fixed_deck_keeps_the_papers_theta():
    assert build_problem("vertical", PAPER, horizon=5).theta_layout.names == ["x0", "d", "b"]
    assert build_problem("inner_v", PAPER, horizon=5).theta_layout.names == ["x0", "x_ref", "u_ref", "d"]


@pytest.mark.parametrize("name", ["vertical", "inner_v"])
def test_predicted_deck_adds_pad_margin_and_floor(name):
    names = build_problem(name, DECK, horizon=5).theta_layout.names
    assert names[-3:] == ["pad", "pad_margin", "floor"]


def _solve_vertical(config, pad, floor, x0=(2.0, 0.0), margin=None, **extra):
    qp = build_problem("vertical", config, horizon=N)
    solver = make_solver("python", qp, config.solver)
    theta = qp.pack_theta(x0=np.array(x0), d=np.zeros(N + 1), b=np.ones(N + 1), pad=pad,
                          pad_margin=np.zeros(N + 1) if margin is None else margin,
                          floor=floor, **extra)
    result = solver.solve(theta)
    assert result.ok, result.status
    return qp.unpack(result.z)


def test_the_uavs_own_motion_follows_the_papers_model_under_the_relative_plan():
    pad = heave(N, DECK.sample_time)
    plan = _solve_vertical(DECK, pad, np.zeros(N + 1))
    model = uav_vertical(DECK)
    own = plan["x"] + pad  # s = r + π: the UAV's altitude and vertical speed
    np.testing.assert_allclose(own[1:], own[:-1] @ model.A.T + plan["u"] @ model.B.T, atol=2e-3)


def test_the_touchdown_row_limits_the_closing_speed_not_the_uavs_own():
    pad = heave(N, DECK.sample_time, amplitude=0.8, period=4.0)
    plan = _solve_vertical(DECK, pad, np.zeros(N + 1), x0=(0.6, 0.0))
    landing = DECK.landing
    h, closing = plan["x"][:, 0], plan["x"][:, 1]
    assert np.all(closing + landing.touchdown_k_l * h
                  >= -landing.touchdown_closing_mps - 1e-2)  # slacks are exact penalties
    own = closing + pad[:, 1]
    assert np.ptp(own) > np.ptp(closing)  # the UAV moves with the deck to keep the limit


def test_the_landing_touchdown_profile_replaces_the_uavs_row_only_with_the_predicted_deck():
    """landing.touchdown_k_l / touchdown_closing_mps shape the closing-speed row of (2) with
    the predicted deck: the plan descends faster high up and touches down slower."""
    k_l, closing_mps = 1.6, 0.1  # not the defaults: the keys themselves are read
    assert (DECK.landing.touchdown_k_l, DECK.landing.touchdown_closing_mps) != (k_l, closing_mps)
    profile = {"landing.touchdown_k_l": k_l, "landing.touchdown_closing_mps": closing_mps}
    steep = DECK.with_overrides(profile)
    pad = heave(N, DECK.sample_time, amplitude=0.8, period=4.0)
    plan = _solve_vertical(steep, pad, np.zeros(N + 1), x0=(0.6, 0.0))
    h, closing = plan["x"][:, 0], plan["x"][:, 1]
    assert np.all(closing + k_l * h >= -closing_mps - 1e-2)  # slacks are exact penalties
    low = h < 0.1
    assert low.any() and np.all(-closing[low] <= closing_mps + k_l * 0.1 + 1e-2)
    assert np.min(closing) < DECK.uav.vertical.w_min_land - 0.1  # faster than 0.3 m/s high up
    assert (qp_fingerprint(build_problem("vertical", steep, horizon=5))
            != qp_fingerprint(build_problem("vertical", DECK, horizon=5)))
    fixed = PAPER.with_overrides(profile)
    assert (qp_fingerprint(build_problem("vertical", fixed, horizon=5))
            == qp_fingerprint(build_problem("vertical", PAPER, horizon=5)))


def test_the_floor_holds_the_uav_at_the_decision_height_above_the_heaving_pad():
    pad = heave(N, DECK.sample_time)
    floor = np.full(N + 1, 0.8)
    plan = _solve_vertical(DECK, pad, floor, x0=(0.8, 0.0))
    assert np.all(plan["x"][:, 0] >= 0.8 - 1e-2)
    assert np.all(plan["x"][N // 2:, 0] <= 0.8 + 0.1)  # pulled down onto the floor, not above


def test_deck_and_disturbance_drifts_add_up():
    config = DECK.with_overrides({"estimation.disturbance": "on"})
    pad = heave(N, config.sample_time)
    d = np.array([0.4])
    plan = _solve_vertical(config, pad, np.zeros(N + 1), disturbance=d)
    model = uav_vertical(config)
    own = plan["x"] + pad
    expected = own[:-1] @ model.A.T + plan["u"] @ model.B.T + disturbance_matrix(model) @ d
    np.testing.assert_allclose(own[1:], expected, atol=2e-3)


def test_the_margin_raises_the_safety_row_outside_the_landing_disc_only():
    qp = build_problem("vertical", DECK, horizon=4)
    nominal = qp.spec.nominal(4)
    base = qp.evaluate(qp.pack_theta(**(nominal | {"d": np.array([5.0, 5.0, 1.5, 0.5, 0.5])}))).l.copy()
    raised = qp.evaluate(qp.pack_theta(**(nominal | {"d": np.array([5.0, 5.0, 1.5, 0.5, 0.5]),
                                                     "pad_margin": np.full(5, 0.3)})))
    diff = (raised.l - base)[qp.equality_rows.stop:].reshape(5, -1)
    assert np.allclose(diff.max(axis=1), [0.3, 0.3, 0.3, 0.0, 0.0])
