"""The touchdown window's distance rules: commit only near the pad centre, and a committed UAV
carried off it in the last decimetres goes around or holds its height."""

from __future__ import annotations

import numpy as np
import pytest

from dmpc_codegen.agents.touchdown_window import DRIFT_ALLOWANCE_M, TouchdownTiming
from dmpc_codegen.errors import ConfigError

from .test_touchdown_window import CONFIG, L, forecast

COMMIT, GO_AROUND = 0.2, 0.3
NEAR = CONFIG.with_overrides({"landing.commit_distance_m": COMMIT,
                              "landing.go_around_distance_m": GO_AROUND})
HOLD = NEAR.with_overrides({"landing.off_centre": "hold"})
LOW = (L.abort_below_m + L.decision_height_m) / 2  # committed, descending, above the abort height


def committed(config) -> TouchdownTiming:
    timing = TouchdownTiming(config)
    timing.theta(0, L.decision_height_m, COMMIT / 2, forecast(), 41)
    assert timing.committed
    return timing


def test_the_uav_does_not_commit_beyond_the_commit_distance():
    timing = TouchdownTiming(NEAR)
    for step in range(3):  # an open window, settled at the decision height, but off the centre
        theta = timing.theta(step, L.decision_height_m, COMMIT + 0.01, forecast(start=step), 41)
        assert not timing.committed and np.all(theta["floor"] == L.decision_height_m)
    timing.theta(3, L.decision_height_m, COMMIT - 0.01, forecast(start=3), 41)
    assert timing.committed and timing.counters.commits == 1


@pytest.mark.parametrize("config", [NEAR, HOLD])
def test_a_committed_uav_within_the_go_around_distance_descends_on(config):
    timing = committed(config)
    for step in range(1, 4):
        theta = timing.theta(step, LOW, GO_AROUND - 0.01, forecast(start=step), 41)
        assert timing.committed and np.all(theta["floor"] == 0.0)
    assert timing.counters.go_arounds == 0


def test_a_committed_uav_carried_beyond_the_go_around_distance_above_the_abort_height_goes_around():
    timing = committed(NEAR)
    theta = timing.theta(1, LOW, GO_AROUND + 0.01, forecast(start=1), 41)
    assert not timing.committed and timing.counters.go_arounds == 1
    assert np.all(theta["floor"] == L.decision_height_m)  # back up to wait for a new window


def test_below_the_abort_height_a_committed_uav_beyond_the_go_around_distance_lands():
    for config in (NEAR, HOLD):
        timing = committed(config)
        theta = timing.theta(1, L.abort_below_m / 2, GO_AROUND + 0.1, forecast(start=1), 41)
        assert timing.committed and np.all(theta["floor"] == 0.0)


def test_a_holding_uav_keeps_the_height_it_strayed_at_until_it_is_back_within_the_commit_distance():
    timing = committed(HOLD)
    theta = timing.theta(1, LOW, GO_AROUND + 0.01, forecast(start=1), 41)
    assert timing.committed and timing.counters.go_arounds == 0
    np.testing.assert_array_equal(theta["floor"], LOW)  # a deck at rest: no rise ahead
    lower = timing.theta(2, LOW - 0.05, (COMMIT + GO_AROUND) / 2, forecast(start=2), 41)
    np.testing.assert_array_equal(lower["floor"], LOW)  # between the limits: still held there
    back = timing.theta(3, LOW - 0.05, COMMIT, forecast(start=3), 41)
    assert timing.committed and np.all(back["floor"] == 0.0)
    assert timing.counters.commits == 1


def test_a_holding_uav_whose_window_closes_goes_around_to_the_decision_height():
    timing = committed(HOLD)
    timing.theta(1, LOW, GO_AROUND + 0.01, forecast(start=1), 41)
    theta = timing.theta(2, LOW, GO_AROUND + 0.01, forecast(start=2, tilt_from=0), 41)
    assert not timing.committed and timing.counters.go_arounds == 1
    assert np.all(theta["floor"] == L.decision_height_m)
    again = timing.theta(3, L.decision_height_m, COMMIT / 2, forecast(start=3), 41)
    assert timing.committed and np.all(again["floor"] == 0.0)  # no height held from before


@pytest.mark.parametrize("keys, message", [
    ({"landing.go_around_distance_m": 0.3},
     r"^landing\.go_around_distance_m: needs landing\.commit_distance_m set, got 0\.3$"),
    ({"landing.commit_distance_m": 0.3, "landing.go_around_distance_m": 0.2},
     r"^landing\.go_around_distance_m: needs landing\.commit_distance_m at most it \(0\.3\), "
     r"got 0\.2$")])
def test_a_go_around_distance_inside_the_commit_distance_is_refused_by_name(keys, message):
    with pytest.raises(ConfigError, match=message):
        CONFIG.with_overrides(keys)
    equal = CONFIG.with_overrides({"landing.commit_distance_m": 0.3,
                                   "landing.go_around_distance_m": 0.3})
    assert equal.landing.go_around_distance_m == equal.landing.commit_distance_m


def test_with_the_distance_keys_null_the_decisions_are_those_of_their_implied_values():
    """Null commits inside the landing disc by the drift allowance and goes around only out
    of the disc: the same decisions, step by step, as those limits set explicitly (a go-around
    distance at d_l never fires inside the disc), on a random walk through heights,
    distances and forecasts."""
    implied = CONFIG.with_overrides({
        "landing.commit_distance_m": CONFIG.safety.d_l - DRIFT_ALLOWANCE_M,
        "landing.go_around_distance_m": CONFIG.safety.d_l})
    rng = np.random.default_rng(7)
    timings = [TouchdownTiming(CONFIG), TouchdownTiming(implied)]
    for step in range(400):
        h = rng.uniform(0.0, 1.2)
        d = rng.uniform(0.0, 1.3)
        f = forecast(tilt=rng.uniform(0.0, 9.0), start=step - int(rng.integers(0, 3)))
        floors = [t.theta(step, h, d, f, 41)["floor"] for t in timings]
        np.testing.assert_array_equal(floors[0], floors[1])
        assert timings[0].committed == timings[1].committed
    assert vars(timings[0].counters) == vars(timings[1].counters)
    assert timings[0].counters.commits > 5 and timings[0].counters.go_arounds > 5


def test_with_a_distance_lead_the_rules_test_the_distance_its_growth_reaches_that_far_ahead():
    """Growing at 1 m/s, 0.1 m inside a limit is 0.15 m beyond it 0.25 s ahead: the commit
    waits and a committed UAV goes around; a steady or shrinking distance counts as itself."""
    from dmpc_codegen.agents.touchdown_window import RATE_SPAN_S
    lead, dt = 0.25, CONFIG.sample_time
    assert 2 * dt == pytest.approx(RATE_SPAN_S)  # the rate: the change over the last 2 steps
    timing = TouchdownTiming(NEAR.with_overrides({"landing.distance_lead_s": lead}))
    h_dec, near = L.decision_height_m, COMMIT - 0.1
    for step, d in enumerate([near - 2 * dt, near - dt]):  # no forecast yet: no window
        timing.theta(step, h_dec, d, None, 41)
    timing.theta(2, h_dec, near, forecast(start=2), 41)
    assert not timing.committed
    for step in (3, 4):  # steady: the current distance
        timing.theta(step, h_dec, near, forecast(start=step), 41)
    assert timing.committed
    timing.theta(5, LOW, near + dt, forecast(start=5), 41)  # 0.5 m/s: 0.275 m ahead
    assert timing.committed
    timing.theta(6, LOW, near + 2 * dt, forecast(start=6), 41)  # 1 m/s: 0.45 m ahead
    assert not timing.committed and timing.counters.go_arounds == 1
    assert near + 2 * dt < GO_AROUND - 0.05  # itself well within the go-around distance
    shrinking = TouchdownTiming(NEAR.with_overrides({"landing.distance_lead_s": lead}))
    for step, d in enumerate([COMMIT + 0.01 + 2 * dt, COMMIT + 0.01 + dt]):  # at 1 m/s
        shrinking.theta(step, h_dec, d, None, 41)
    shrinking.theta(2, h_dec, COMMIT + 0.01, forecast(start=2), 41)  # no credit ahead
    assert not shrinking.committed


def test_after_centre_wait_the_commit_distance_is_the_default_again_and_a_hold_ends():
    """Waiting is bounded: counted over the pad waiting and holding, beyond ``centre_wait_s``
    the UAV commits inside the disc by the drift allowance and descends on off the centre."""
    bounded = HOLD.with_overrides({"landing.centre_wait_s": 1.0})
    steps = int(round(1.0 / CONFIG.sample_time))
    off = (COMMIT + CONFIG.safety.d_l - DRIFT_ALLOWANCE_M) / 2  # beyond commit_distance_m only
    timing = TouchdownTiming(bounded)
    for step in range(steps):
        timing.theta(step, L.decision_height_m, off, forecast(start=step), 41)
        assert not timing.committed
    timing.theta(steps, L.decision_height_m, off, forecast(start=steps), 41)
    assert timing.committed
    held = committed(bounded)
    for step in range(1, steps + 1):  # 1 step of waiting, then holding
        theta = held.theta(step, LOW, GO_AROUND + 0.01, forecast(start=step), 41)
        assert np.all(theta["floor"] == LOW)
    theta = held.theta(steps + 1, LOW, GO_AROUND + 0.01, forecast(start=steps + 1), 41)
    assert held.committed and np.all(theta["floor"] == 0.0)


def test_after_centre_wait_a_hold_ends_also_beyond_the_default_commit_distance():
    """Held between d_l − 0.25 m and d_l (in the disc, beyond the default commit distance)
    when ``centre_wait_s`` runs out: the hold ends there too (it held on for good)."""
    bounded = HOLD.with_overrides({"landing.centre_wait_s": 1.0})
    steps = int(round(1.0 / CONFIG.sample_time))
    wide = (2 * CONFIG.safety.d_l - DRIFT_ALLOWANCE_M) / 2
    held = committed(bounded)
    for step in range(1, steps + 1):
        theta = held.theta(step, LOW, wide, forecast(start=step), 41)
        assert held.committed and np.all(theta["floor"] == LOW)
    for step in range(steps + 1, steps + 4):
        theta = held.theta(step, LOW, wide, forecast(start=step), 41)
        assert held.committed and np.all(theta["floor"] == 0.0)


@pytest.mark.parametrize("keys, message", [
    ({"landing.off_centre": "hold"},
     r"^landing\.off_centre: needs landing\.go_around_distance_m set, got hold$"),
    ({"landing.centre_wait_s": 10.0},
     r"^landing\.centre_wait_s: needs landing\.commit_distance_m set, got 10$")])
def test_a_distance_rule_left_without_effect_by_the_others_is_refused_by_name(keys, message):
    """``off_centre`` acts only beyond a go-around distance, ``centre_wait_s`` bounds only
    the set rules: alone, each would be accepted and do nothing."""
    with pytest.raises(ConfigError, match=message):
        CONFIG.with_overrides(keys)
