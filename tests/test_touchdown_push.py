"""The touchdown push: a committed UAV aims ``landing.touchdown_push_m`` below the predicted
pad, so that a height estimate a few centimetres off does not leave it hovering over the deck."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from dmpc_codegen.agents.touchdown_window import TouchdownTiming
from dmpc_codegen.backends import make_solver
from dmpc_codegen.codegen.manifest import qp_fingerprint
from dmpc_codegen.config import load_config
from dmpc_codegen.errors import ConfigError
from dmpc_codegen.models import uav_vertical
from dmpc_codegen.problems import build_problem

DECK = load_config("configs/paper.yaml").with_overrides({"landing.deck": "predicted"})
L = DECK.landing
N = 20
M = 200  # forecast entries
BIAS_M = 0.08
"""The true height above the estimate: the fix noise of the sea-state-3 draw that hovered."""


def calm(start: int = 0):
    """A converged forecast of a pad at rest with a small tilt and σ 5 cm (entry j: start + j)."""
    return SimpleNamespace(height=np.zeros(M), vertical_speed=np.zeros(M), tilt_deg=np.ones(M),
                           sigma_height=np.full(M, 0.05), sigma_vertical_speed=np.zeros(M),
                           sigma_tilt_deg=np.zeros(M), dt=DECK.sample_time, converged=True,
                           valid_from_step=start)


def pushing(push: float) -> TouchdownTiming:
    """Committed at step 0 from the decision height, at step 1 within the landing tolerance
    by its own estimate (and not touched down: the run goes on)."""
    timing = TouchdownTiming(DECK.with_overrides({"landing.touchdown_push_m": push}))
    timing.update(0, L.decision_height_m, 0.2, calm())
    assert timing.committed and not timing.pushing
    timing.update(1, DECK.landing_tolerance_m - 0.01, 0.2, calm(1))
    assert timing.committed and timing.pushing
    return timing


def fly_committed(push: float, steps: int = 120) -> tuple[np.ndarray, list[float]]:
    """Closed loop of problem (2) (N = 20, python) over a pad at rest from the decision height,
    the estimate BIAS_M below the truth: the true states flown, until the true height is
    within the landing tolerance (a touchdown)."""
    config = DECK.with_overrides({"landing.touchdown_push_m": push})
    qp = build_problem("vertical", config, horizon=N)
    solver = make_solver("python", qp, config.solver)
    model, timing = uav_vertical(config), TouchdownTiming(config)
    state, flown = np.array([L.decision_height_m, 0.0]), []
    for step in range(steps):
        flown.append(state.copy())
        if state[0] <= config.landing_tolerance_m:
            break
        estimate = state - np.array([BIAS_M, 0.0])
        theta = timing.theta(step, estimate[0], 0.2, calm(step), N + 1)
        result = solver.solve(qp.pack_theta(x0=estimate, d=np.zeros(N + 1), b=np.ones(N + 1),
                                            **theta))
        assert result.ok and timing.committed
        state = model.A @ state + model.B @ qp.unpack(result.z)["u"][0]
    return np.array(flown), timing


def test_a_committed_uav_with_a_biased_height_estimate_hovers_without_the_push():
    flown, _ = fly_committed(0.0)
    assert flown[-1, 0] > DECK.landing_tolerance_m  # never touched down
    # it settled where its estimate reads the pad: BIAS_M above the deck
    np.testing.assert_allclose(flown[-20:, 0], BIAS_M, atol=0.01)


def test_with_the_push_the_biased_uav_descends_to_contact_within_the_closing_speed_cap():
    push = 0.05
    flown, _ = fly_committed(push)
    h, w = flown[-1]
    assert h <= DECK.landing_tolerance_m
    # the pushed pad also rises k_l·push faster: the touchdown row caps the closing speed at
    # closing + k_l·h_est, as without the push (a pad lower only: closing + k_l·(h_est + push))
    assert -w <= L.touchdown_closing_mps + L.touchdown_k_l * (h - BIAS_M) + 0.01


def test_the_push_lowers_the_pad_and_widens_the_margin_after_the_current_step_only():
    push, now = 0.05, 1
    timing, plain = pushing(push), pushing(0.0)
    f = calm(now)
    theta, base = timing.fields(now, f, N + 1), plain.fields(now, f, N + 1)
    np.testing.assert_array_equal(base["pad"], np.zeros((N + 1, 2)))
    np.testing.assert_array_equal(base["pad_margin"], np.full(N + 1, L.band_sigmas * 0.05))
    # entry 0 is the step whose measured height is x0: the pad there is the forecast's
    assert theta["pad"][0, 0] == base["pad"][0, 0] and theta["pad_margin"][0] == base["pad_margin"][0]
    np.testing.assert_allclose(theta["pad"][1:, 0], base["pad"][1:, 0] - push)
    np.testing.assert_allclose(theta["pad"][1:, 1], base["pad"][1:, 1] + L.touchdown_k_l * push)
    np.testing.assert_allclose(theta["pad_margin"][1:], base["pad_margin"][1:] + push)
    np.testing.assert_array_equal(theta["floor"], base["floor"])
    # a problem starting later (the cascade's next outer problem, x0 from a pushed plan):
    # every entry lowered
    later = timing.fields(now + 5, f, N + 1)
    np.testing.assert_allclose(later["pad"], np.tile([-push, L.touchdown_k_l * push], (N + 1, 1)))


def test_the_push_acts_only_on_a_committed_uav_that_believes_itself_on_the_pad():
    """Waiting, or committed and still above the landing tolerance by its estimate, the θ is
    the forecast's; once within it the push holds (latched) until a go-around."""
    timing = TouchdownTiming(DECK.with_overrides({"landing.touchdown_push_m": 0.1}))
    unpushed = {"pad": np.zeros((N + 1, 2)), "pad_margin": np.full(N + 1, L.band_sigmas * 0.05)}

    def step(k, h, d=0.2, f=None):
        timing.update(k, h, d, calm(k) if f is None else f)
        return timing.fields(k, calm(k) if f is None else f, N + 1)

    for k, h, d in ((0, L.decision_height_m, 3.0), (1, 0.01, 3.0)):  # not over the pad
        theta = step(k, h, d)
        assert not timing.committed and not timing.pushing
        np.testing.assert_array_equal(theta["pad"], unpushed["pad"])
    theta = step(2, L.decision_height_m)
    assert timing.committed and not timing.pushing
    np.testing.assert_array_equal(theta["pad_margin"], unpushed["pad_margin"])
    step(3, DECK.landing_tolerance_m)
    assert timing.pushing
    theta = step(4, DECK.landing_tolerance_m + 0.02)  # the estimate's noise: still pushing
    assert timing.pushing and theta["pad"][1, 0] == -0.1
    steep = calm(5)
    steep.tilt_deg = np.full(M, L.late_tilt_deg + 1.0)
    step(5, L.abort_below_m + 0.1, f=steep)  # a go-around ends it
    assert not timing.committed and not timing.pushing


@pytest.mark.parametrize("name", ["vertical", "inner_v"])
def test_the_push_changes_no_problem_only_its_theta_values(name):
    pushed = DECK.with_overrides({"landing.touchdown_push_m": 0.1})
    assert (qp_fingerprint(build_problem(name, pushed, horizon=5))
            == qp_fingerprint(build_problem(name, DECK, horizon=5)))


@pytest.mark.parametrize("value, message", [
    (-0.01, r"^landing\.touchdown_push_m: must be non-negative, got -0\.01$"),
    (0.6, r"^landing\.touchdown_push_m: must be .*0\.5.*, got 0\.6$"),
])
def test_the_push_out_of_its_bounds_is_refused_by_name(value, message):
    with pytest.raises(ConfigError, match=message):
        DECK.with_overrides({"landing.touchdown_push_m": value})


def test_the_push_on_a_fixed_deck_is_refused_by_name():
    fixed = load_config("configs/paper.yaml")
    with pytest.raises(ConfigError, match=r"^landing\.touchdown_push_m: needs landing\.deck: "
                                          r"predicted, got landing\.deck: fixed$"):
        fixed.with_overrides({"landing.touchdown_push_m": 0.05})
    assert fixed.with_overrides({"landing.touchdown_push_m": 0.0}).landing.touchdown_push_m == 0


def test_the_pushed_plan_goes_below_the_pad_within_the_touchdown_row_of_the_true_height():
    """One solve of (2) (N = 40) with a committed UAV's pushed θ, descending on the row at
    5 cm: the plan aims below the pad, and its closing speed keeps −ḣ ≤ k_l·h + closing on
    the height to the pad itself (a pad lowered only would allow k_l·push more: 0.06 m/s here)."""
    push, horizon = 0.1, 40
    qp = build_problem("vertical", DECK, horizon=horizon)
    theta = pushing(push).fields(1, calm(1), horizon + 1)
    x0 = np.array([0.05, -(L.touchdown_k_l * 0.05 + L.touchdown_closing_mps)])
    result = make_solver("python", qp, DECK.solver).solve(
        qp.pack_theta(x0=x0, d=np.zeros(horizon + 1), b=np.ones(horizon + 1), **theta))
    assert result.ok
    x = qp.unpack(result.z)["x"]
    h, closing = (x + theta["pad"]).T  # the pad at rest: π' − π is the θ pad itself
    assert h.min() < -push / 2  # aims below the pad: it descends until contact
    above = h >= 0
    assert np.all(-closing[above] <= L.touchdown_k_l * h[above] + L.touchdown_closing_mps + 5e-3)


def test_a_held_uav_keeps_its_height_to_the_pad_though_it_was_pushing():
    """Committed, pushing (its estimate read the pad), then carried off the centre above
    ``abort_below_m`` with ``off_centre: hold``: one solve of (2) keeps the height it strayed
    at to the pad itself (a push latched across the hold lowered it by the push: h ≥ H − p),
    and after the hold the descent is the plain one until its estimate reads the pad again."""
    push, held = 0.05, L.abort_below_m + 0.05
    config = DECK.with_overrides({"landing.touchdown_push_m": push, "landing.off_centre": "hold",
                                  "landing.commit_distance_m": 0.2,
                                  "landing.go_around_distance_m": 0.3})
    timing = TouchdownTiming(config)
    timing.update(0, L.decision_height_m, 0.1, calm())
    timing.update(1, DECK.landing_tolerance_m - 0.01, 0.1, calm(1))
    assert timing.committed and timing.pushing
    theta = timing.theta(2, held, 0.31, calm(2), N + 1)
    assert timing.committed and timing.counters.go_arounds == 0
    qp = build_problem("vertical", config, horizon=N)
    result = make_solver("python", qp, config.solver).solve(qp.pack_theta(
        x0=np.array([held, 0.0]), d=np.zeros(N + 1), b=np.ones(N + 1), **theta))
    assert result.ok
    h = (qp.unpack(result.z)["x"] + theta["pad"])[:, 0]  # the pad at rest: π' − π is θ's pad
    assert h.min() >= held - 1e-3
    back = timing.theta(3, held, 0.1, calm(3), N + 1)  # back within the commit distance
    assert timing.committed and not timing.pushing
    np.testing.assert_array_equal(back["pad"], np.zeros((N + 1, 2)))
    timing.update(4, DECK.landing_tolerance_m, 0.1, calm(4))
    assert timing.pushing
