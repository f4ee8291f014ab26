"""Timing the touchdown on a moving deck: decision height, windows, go-arounds, bounded waits."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dmpc_codegen.agents.touchdown_window import (ACCEL_SPAN_S, DRIFT_ALLOWANCE_M, TouchdownTiming,
                                                   contact_time, descent_rates)
from dmpc_codegen.config import load_config

CONFIG = load_config("configs/paper.yaml").with_overrides({"landing.deck": "predicted"})
L = CONFIG.landing
M = 200  # forecast entries


def forecast(tilt=1.0, sigma_w=0.0, start=0, converged=True, tilt_from=None):
    tilt_deg = np.full(M, float(tilt))
    if tilt_from is not None:
        tilt_deg[tilt_from:] = L.late_tilt_deg + 1.0  # steep beyond even the late limit
    return SimpleNamespace(height=np.zeros(M), vertical_speed=np.zeros(M), tilt_deg=tilt_deg,
                           sigma_height=np.full(M, 0.05), sigma_vertical_speed=np.full(M, sigma_w),
                           sigma_tilt_deg=np.zeros(M), dt=CONFIG.sample_time,
                           converged=converged, valid_from_step=start)


@pytest.mark.parametrize("profile", [{}, {"landing.touchdown_k_l": None,
                                         "landing.touchdown_closing_mps": None}])
def test_contact_time_is_the_descent_the_touchdown_row_allows_to_the_landing_tolerance(profile):
    config = CONFIG.with_overrides(profile)
    k_l = config.uav.vertical.k_l if profile else L.touchdown_k_l
    closing = -config.uav.vertical.w_min_land if profile else L.touchdown_closing_mps
    for h0 in (0.2, 0.8, 2.0):
        hit = solve_ivp(lambda t, h: [-(k_l * h[0] + closing)], [0, 30], [h0],
                        events=lambda t, h: h[0] - config.landing_tolerance_m,
                        rtol=1e-10, atol=1e-12, dense_output=True)
        assert contact_time(h0, config) == pytest.approx(hit.t_events[0][0], rel=1e-6)
        t = np.linspace(0.0, hit.t_events[0][0], 5)
        np.testing.assert_allclose(descent_rates(h0, config, t),
                                   -(k_l * hit.sol(t)[0] + closing), rtol=1e-5)


def test_without_a_converged_forecast_the_uav_never_goes_below_the_decision_height():
    timing = TouchdownTiming(CONFIG)
    for step, f in enumerate([None, forecast(converged=False)]):
        theta = timing.theta(step, L.decision_height_m, 0.1, f, 41)
        assert np.all(theta["floor"] == L.decision_height_m) and not timing.committed
        assert np.all(theta["pad"] == 0)


def test_a_calm_window_over_the_pad_commits_and_lifts_the_floor():
    timing = TouchdownTiming(CONFIG)
    far = timing.theta(0, L.decision_height_m, 3.0, forecast(), 41)  # not over the pad yet
    assert np.all(far["floor"] == L.decision_height_m)
    theta = timing.theta(1, L.decision_height_m, 0.2, forecast(), 41)
    assert timing.committed and np.all(theta["floor"] == 0.0)
    np.testing.assert_allclose(theta["pad_margin"], L.band_sigmas * 0.05)
    assert timing.counters.commits == 1 and timing.counters.go_arounds == 0


def test_a_window_that_closes_after_commit_is_a_go_around_above_the_abort_height():
    timing = TouchdownTiming(CONFIG)
    timing.theta(0, L.decision_height_m, 0.2, forecast(), 41)
    assert timing.committed
    revised = forecast(tilt_from=0)  # the revised forecast: a steep deck from now on
    theta = timing.theta(1, 0.5, 0.2, revised, 41)
    assert not timing.committed and timing.counters.go_arounds == 1
    assert np.all(theta["floor"] == L.decision_height_m)


def test_below_the_abort_height_the_descent_completes():
    timing = TouchdownTiming(CONFIG)
    timing.theta(0, L.decision_height_m, 0.2, forecast(), 41)
    timing.theta(1, L.abort_below_m / 2, 0.2, forecast(tilt_from=0), 41)
    assert timing.committed and timing.counters.go_arounds == 0


def test_waiting_is_bounded_the_late_limits_apply_after_max_wait():
    timing = TouchdownTiming(CONFIG)
    between = forecast(tilt=(L.max_tilt_deg + L.late_tilt_deg) / 2)
    wait = int(np.ceil(L.max_wait_s / CONFIG.sample_time))
    for step in range(wait):
        timing.theta(step, L.decision_height_m, 0.2, between.__class__(**{**vars(between), "valid_from_step": step}), 41)
        assert not timing.committed
    timing.theta(wait + 1, L.decision_height_m, 0.2,
                 between.__class__(**{**vars(between), "valid_from_step": wait + 1}), 41)
    assert timing.committed


def test_an_old_forecast_is_not_used_to_commit():
    timing = TouchdownTiming(CONFIG)
    old = int(1.5 / CONFIG.sample_time)
    timing.theta(old, L.decision_height_m, 0.2, forecast(start=0), 41)
    assert not timing.committed


def test_the_vertical_speed_band_closes_the_window():
    timing = TouchdownTiming(CONFIG)
    sigma = (L.max_closing_speed_mps - L.touchdown_closing_mps) / L.band_sigmas
    timing.theta(0, L.decision_height_m, 0.2, forecast(sigma_w=sigma * 1.01), 41)
    assert not timing.committed
    timing.theta(1, L.decision_height_m, 0.2, forecast(sigma_w=sigma * 0.99, start=1), 41)
    assert timing.committed


def test_a_steep_deck_just_after_the_predicted_contact_keeps_the_uav_waiting():
    """The descent's duration is uncertain: the tilt must be within the limit over ± the
    contact span around the predicted contact, not at that one instant."""
    CONTACT_SPAN_S = L.contact_span_s
    ahead = contact_time(L.decision_height_m, CONFIG) / CONFIG.sample_time
    spike = int(np.ceil(ahead + 0.5 * CONTACT_SPAN_S / CONFIG.sample_time))
    steep = forecast()
    steep.tilt_deg[spike:spike + 2] = L.late_tilt_deg + 1.0
    timing = TouchdownTiming(CONFIG)
    timing.theta(0, L.decision_height_m, 0.2, steep, 41)
    assert not timing.committed
    past = forecast()
    past.tilt_deg[spike + int(CONTACT_SPAN_S / CONFIG.sample_time) + 2:] = L.late_tilt_deg + 1.0
    timing.theta(1, L.decision_height_m, 0.2, past.__class__(**{**vars(past), "valid_from_step": 1}), 41)
    assert timing.committed  # a steep deck well after the contact does not matter


def test_the_closing_speed_band_is_the_one_of_the_next_replanning_not_of_the_contact():
    """Problem (2) replans on every forecast: the pad-speed error that reaches the contact is
    the one over one step, however wide the band is seconds ahead."""
    growing = forecast()
    growing.sigma_vertical_speed[:] = np.linspace(0.0, 1.0, M)
    timing = TouchdownTiming(CONFIG)
    timing.theta(0, L.decision_height_m, 0.2, growing, 41)
    assert timing.committed


def test_a_committed_uav_goes_around_on_the_mean_tilt_at_the_contact_beyond_the_late_limit():
    timing = TouchdownTiming(CONFIG)
    timing.theta(0, L.decision_height_m, 0.2, forecast(), 41)
    banded = forecast(tilt=(L.max_tilt_deg + L.late_tilt_deg) / 2, start=1)
    banded.sigma_tilt_deg[:] = 3.0  # beyond the limits with its band: it would not commit
    timing.theta(1, 0.3, 0.2, banded, 41)
    assert timing.committed and timing.counters.go_arounds == 0
    ahead = int(round(contact_time(0.3, CONFIG) / CONFIG.sample_time))
    steep_before = forecast(start=2)
    steep_before.tilt_deg[ahead - 3:ahead - 1] = L.late_tilt_deg + 0.5  # before the contact
    timing.theta(4, 0.3, 0.2, steep_before, 41)
    assert timing.committed
    timing.theta(5, 0.3, 0.2, forecast(tilt=L.late_tilt_deg + 0.5, start=5), 41)
    assert not timing.committed and timing.counters.go_arounds == 1


def test_the_uav_commits_only_inside_the_landing_disc_by_the_drift_allowance():
    timing = TouchdownTiming(CONFIG)
    edge = CONFIG.safety.d_l - DRIFT_ALLOWANCE_M
    timing.theta(0, L.decision_height_m, edge + 0.01, forecast(), 41)
    assert not timing.committed
    timing.theta(1, L.decision_height_m, edge - 0.01, forecast(start=1), 41)
    assert timing.committed


def test_the_uav_does_not_commit_to_a_descent_it_cannot_follow_on_the_steep_profile():
    """With a steep touchdown profile the descent starts fast: a deck falling at a speed the
    UAV could follow at the contact speed is too fast at the start of the descent."""
    steep = CONFIG.with_overrides({"landing.touchdown_k_l": 1.0,
                                   "landing.touchdown_closing_mps": 0.15})
    w_min = steep.uav.vertical.speed_bounds[0]
    start_rate = -(1.0 * L.decision_height_m + 0.15)
    falling = forecast()
    falling.vertical_speed[:] = w_min - start_rate - 0.05  # 0.05 m/s short at the start
    assert falling.vertical_speed[0] - 0.15 > w_min  # followable at the contact speed
    timing = TouchdownTiming(steep)
    timing.theta(0, L.decision_height_m, 0.2, falling, 41)
    assert not timing.committed
    rising = forecast(start=1)
    rising.vertical_speed[:] = steep.uav.vertical.speed_bounds[1] + 0.3  # faster than it climbs
    timing.theta(1, L.decision_height_m, 0.2, rising, 41)
    assert not timing.committed
    timing.theta(2, L.decision_height_m, 0.2, forecast(start=2), 41)
    assert timing.committed


def test_the_uav_does_not_commit_to_a_deck_falling_faster_than_it_may_follow():
    v = CONFIG.uav.vertical
    falling = forecast()
    falling.vertical_speed[:] = v.speed_bounds[0] - v.w_min_land - 0.05
    timing = TouchdownTiming(CONFIG)
    timing.theta(0, L.decision_height_m, 0.2, falling, 41)
    assert not timing.committed


def test_the_closing_band_does_not_flicker_with_the_forecasts_age_nor_abort_a_descent():
    """The cascade's USV sends a forecast every c steps: the band that gates the commit is
    the one c + 1 entries after the forecast's start, whatever its age, and a committed UAV
    does not go around on it (it is the forecast's, not the deck's phase)."""
    c = CONFIG.outer_period
    growing = forecast()
    growing.sigma_vertical_speed[:] = np.linspace(0.0, 0.5, M)
    limit = L.max_closing_speed_mps - L.touchdown_closing_mps
    growing.sigma_vertical_speed[c + 1] = 0.9 * limit / L.band_sigmas
    decisions = []
    for age in range(c):
        timing = TouchdownTiming(CONFIG, period_steps=c)
        timing.theta(age, L.decision_height_m, 0.2, growing, 41)
        decisions.append(timing.committed)
    assert decisions == [True] * c
    wide = forecast()
    wide.sigma_vertical_speed[:] = 10.0  # a band no commit passes
    timing.theta(c + 1, 0.3, 0.2, wide.__class__(**{**vars(wide), "valid_from_step": c}), 41)
    assert timing.committed and timing.counters.go_arounds == 0


def test_a_waiting_uav_drifting_out_of_the_landing_disc_keeps_the_safety_height_of_its_distance():
    from dmpc_codegen.agents.touchdown_window import DRIFT_ALLOWANCE_M
    from dmpc_codegen.safety import planned_min_height
    timing = TouchdownTiming(CONFIG)
    steep = forecast(tilt=L.late_tilt_deg + 1.0)  # no window: it waits
    assert timing.theta(0, L.decision_height_m, 0.2, steep, 41)["floor"][0] == L.decision_height_m
    d = CONFIG.safety.d_l + 0.1  # a gust carried it out of the disc
    floor = timing.theta(1, L.decision_height_m, d, steep.__class__(**{**vars(steep), "valid_from_step": 1}), 41)["floor"]
    expected = planned_min_height(d + DRIFT_ALLOWANCE_M, CONFIG.safety)
    assert expected > L.decision_height_m
    np.testing.assert_allclose(floor, expected)


def test_a_waiting_uav_keeps_above_a_deck_predicted_to_rise_faster_than_it_climbs():
    from dmpc_codegen.agents.touchdown_window import CLIMB_SHARE
    rate = CLIMB_SHARE * CONFIG.uav.vertical.speed_bounds[1] + 0.5  # 0.5 m/s faster
    rising = forecast(tilt=L.late_tilt_deg + 1.0)  # no window: it waits
    t = np.arange(M) * CONFIG.sample_time
    rising.height[:] = np.minimum(rate * t, rate * 1.0)  # rises for 1 s, then stays
    floor = TouchdownTiming(CONFIG).theta(0, L.decision_height_m, 0.2, rising, 41)["floor"]
    k = np.arange(41)
    outrun = 0.5 * np.maximum(1.0 - t[k], 0.0)  # what the deck gains on it until it stops
    np.testing.assert_allclose(floor, L.decision_height_m + outrun, atol=1e-9)
    slow = forecast(tilt=L.late_tilt_deg + 1.0)
    slow.height[:] = 0.5 * rate * t  # slower than it climbs: the decision height
    floor = TouchdownTiming(CONFIG).theta(0, L.decision_height_m, 0.2, slow, 41)["floor"]
    np.testing.assert_allclose(floor, L.decision_height_m)


def test_the_tilt_band_counts_tilt_band_sigmas_times_in_the_commit_test():
    banded = forecast(tilt=L.max_tilt_deg - 1.0)
    banded.sigma_tilt_deg[:] = 2.0
    strict = TouchdownTiming(CONFIG.with_overrides({"landing.tilt_band_sigmas": 1.0}))
    strict.theta(0, L.decision_height_m, 0.2, banded, 41)  # 4 + 1 × 2 > 5
    assert not strict.committed
    loose = TouchdownTiming(CONFIG.with_overrides({"landing.tilt_band_sigmas": 0.4}))
    loose.theta(0, L.decision_height_m, 0.2, banded, 41)  # 4 + 0.4 × 2 ≤ 5
    assert loose.committed


def _swell(rise_at_contact: float, accel_at_contact: float) -> SimpleNamespace:
    """A calm-tilt forecast whose pad speed around the predicted contact from the decision
    height is ``rise_at_contact`` + ``accel_at_contact``·(t − t_c)."""
    f = forecast()
    t = np.arange(M) * CONFIG.sample_time
    t_c = contact_time(L.decision_height_m, CONFIG)
    f.vertical_speed[:] = rise_at_contact + accel_at_contact * (t - t_c)
    f.height[:] = rise_at_contact * t + accel_at_contact * (t * t / 2 - t_c * t)
    return f


def test_a_window_is_refused_on_a_deck_predicted_to_rise_faster_than_the_limit_at_contact():
    config = CONFIG.with_overrides({"landing.max_pad_rise_mps": 0.3})
    rising = TouchdownTiming(config)
    rising.theta(0, L.decision_height_m, 0.2, _swell(0.35, 0.0), 41)
    assert not rising.committed
    crest = TouchdownTiming(config)
    crest.theta(0, L.decision_height_m, 0.2, _swell(0.25, 0.0), 41)
    assert crest.committed
    unlimited = TouchdownTiming(CONFIG)  # the limit is off by default: the same deck commits
    unlimited.theta(0, L.decision_height_m, 0.2, _swell(0.35, 0.0), 41)
    assert unlimited.committed


def test_a_window_is_refused_on_a_deck_predicted_to_accelerate_upward_at_contact():
    config = CONFIG.with_overrides({"landing.max_pad_accel_mps2": 0.2})
    trough = TouchdownTiming(config)
    trough.theta(0, L.decision_height_m, 0.2, _swell(0.0, 0.3), 41)
    assert not trough.committed
    crest = TouchdownTiming(config)  # a crest: decelerating upward motion is a window
    crest.theta(0, L.decision_height_m, 0.2, _swell(0.0, -0.3), 41)
    assert crest.committed


def test_the_waiting_floor_grows_with_the_forecasts_vertical_speed_band():
    config = CONFIG.with_overrides({"landing.floor_band_s": 0.5})
    waiting = forecast(tilt=L.late_tilt_deg + 1.0)  # no window: it waits
    waiting.sigma_vertical_speed[:] = np.linspace(0.0, 0.4, M)
    floor = TouchdownTiming(config).theta(0, L.decision_height_m, 0.2, waiting, 41)["floor"]
    expected = L.decision_height_m + 0.5 * L.band_sigmas * waiting.sigma_vertical_speed[:41]
    np.testing.assert_allclose(floor, expected)
    plain = TouchdownTiming(CONFIG).theta(0, L.decision_height_m, 0.2, waiting, 41)["floor"]
    np.testing.assert_allclose(plain, L.decision_height_m)
    committed = TouchdownTiming(config)  # a committed UAV's floor is 0 whatever the band
    assert np.all(committed.theta(0, L.decision_height_m, 0.2, forecast(), 41)["floor"] == 0)


def test_a_committed_uav_goes_around_beyond_the_go_around_tilt_not_the_late_window_tilt():
    config = CONFIG.with_overrides({"landing.late_tilt_deg": L.max_tilt_deg,
                                    "landing.go_around_tilt_deg": 7.0})
    between = forecast(tilt=6.0)  # beyond the late window's 5°, within the go-around's 7°
    for limit_set, goes_around in ((config, False), (CONFIG.with_overrides(
            {"landing.late_tilt_deg": L.max_tilt_deg}), True)):
        timing = TouchdownTiming(limit_set)
        timing.theta(0, L.decision_height_m, 0.2, forecast(), 41)
        assert timing.committed
        timing.theta(1, 0.4, 0.2, between.__class__(**{**vars(between), "valid_from_step": 1}), 41)
        assert timing.counters.go_arounds == int(goes_around)
    timing = TouchdownTiming(config)
    timing.theta(0, L.decision_height_m, 0.2, forecast(), 41)
    timing.theta(1, 0.4, 0.2, forecast(tilt=7.5, start=1), 41)
    assert timing.counters.go_arounds == 1


def test_a_late_window_keeps_the_late_tilt_limit_when_the_go_around_tilt_is_set_apart():
    config = CONFIG.with_overrides({"landing.late_tilt_deg": L.max_tilt_deg,
                                    "landing.go_around_tilt_deg": 7.0})
    timing = TouchdownTiming(config)
    wait = int(np.ceil(L.max_wait_s / CONFIG.sample_time)) + 2
    for step in range(wait):  # 6° never opens a window, however long the UAV waits
        timing.theta(step, L.decision_height_m, 0.2, forecast(tilt=6.0, start=step), 41)
    assert not timing.committed


def test_the_go_around_tilt_below_the_commit_tilt_is_refused_by_name():
    """With the late window's tilt set to the commit tilt the go-around tilt's floor follows
    it: below it refused (the whole line, the limit it is checked against); at it accepted."""
    from dmpc_codegen.errors import ConfigError
    at_commit = {"landing.late_tilt_deg": L.max_tilt_deg}
    with pytest.raises(ConfigError, match=r"^landing\.go_around_tilt_deg: must be at least "
                                          r"landing\.late_tilt_deg \(5\), got 4$"):
        CONFIG.with_overrides({**at_commit, "landing.go_around_tilt_deg": L.max_tilt_deg - 1.0})
    equal = CONFIG.with_overrides({**at_commit, "landing.go_around_tilt_deg": L.max_tilt_deg})
    assert equal.landing.go_around_tilt_deg == equal.landing.late_tilt_deg == L.max_tilt_deg
    assert L.max_tilt_deg == 5.0  # the message's numbers


def test_the_pad_acceleration_limit_does_not_read_a_forecast_that_ends_at_the_contact_as_flat():
    """The central difference's upper point past the forecast's end would be its last entry
    repeated: half the acceleration, a trough taken for a window. Over the entries there are
    the same swell is refused; a forecast ending before the difference's lower point has no
    acceleration at the contact and no window."""
    ahead = int(round(contact_time(L.decision_height_m, CONFIG) / CONFIG.sample_time))
    t_c = ahead * CONFIG.sample_time
    swell = _swell(0.3 * t_c, 0.3)  # the pad at rest at step 0, rising at 0.3 m/s² through it

    def cut(end):
        return SimpleNamespace(**{k: (v[:end] if isinstance(v, np.ndarray) else v)
                                  for k, v in vars(swell).items()})

    def commits(limit, f):
        timing = TouchdownTiming(CONFIG.with_overrides({"landing.max_pad_accel_mps2": limit}))
        timing.theta(0, L.decision_height_m, 0.2, f, 41)
        return timing.committed

    assert commits(0.35, cut(ahead + 1)) and commits(0.35, swell)  # within a looser limit
    assert not commits(0.2, swell)
    assert not commits(0.2, cut(ahead + 1))  # ends at the contact's entry: still 0.3 m/s²
    n = max(int(round(ACCEL_SPAN_S / CONFIG.sample_time)), 1)
    assert not commits(0.35, cut(ahead - n + 1))  # one entry of the difference: none known


def test_a_go_around_tilt_below_the_late_window_tilt_is_refused_by_name():
    """Between the two a late window commits on a mean tilt the next step's re-check refuses:
    a commit and a go-around every other step (measured with 5.5° against the late 7°: 6 of
    each in 10 steps)."""
    from dmpc_codegen.errors import ConfigError
    with pytest.raises(ConfigError, match=r"^landing\.go_around_tilt_deg: must be at least "
                                          r"landing\.late_tilt_deg \(7\), got 5\.5$"):
        CONFIG.with_overrides({"landing.go_around_tilt_deg": L.late_tilt_deg - 1.5})


def _saturated_contact_s(pad_speed: float) -> float:
    """Contact time (s) from the decision height over a deck moving at ``pad_speed``, the
    UAV's own speed held at no less than 0.8·w_min, integrated independently."""
    w_min = CONFIG.uav.vertical.speed_bounds[0]
    hit = solve_ivp(lambda t, h: [max(-(L.touchdown_k_l * h[0] + L.touchdown_closing_mps),
                                      0.8 * w_min - pad_speed)], [0, 30], [L.decision_height_m],
                    events=lambda t, h: h[0] - CONFIG.landing_tolerance_m, max_step=1e-3)
    return float(hit.t_events[0][0])


def test_a_deck_falling_faster_than_the_profile_allows_opens_a_window_at_the_slower_contact():
    """At 0.5 m/s down, the profile's first −0.65 m/s asks the UAV for −1.15 m/s (beyond its
    −1): no window by default. With saturated_descent the descent at 0.8·w_min is a window,
    tested at its own, later contact: a steep deck just after it keeps the UAV waiting, while
    the same steep entries on a still deck lie past the profile's span and do not."""
    config = CONFIG.with_overrides({"landing.saturated_descent": True})
    dt, t_sat = CONFIG.sample_time, _saturated_contact_s(-0.5)
    assert t_sat > contact_time(L.decision_height_m, CONFIG) + 0.3
    falling = forecast()
    falling.vertical_speed[:] = -0.5
    plain = TouchdownTiming(CONFIG)
    plain.theta(0, L.decision_height_m, 0.2, falling, 41)
    assert not plain.committed
    timing = TouchdownTiming(config)
    timing.theta(0, L.decision_height_m, 0.2, falling, 41)
    assert timing.committed
    spike = int(np.ceil((t_sat + 0.5 * L.contact_span_s) / dt))
    for speed, commits in ((-0.5, False), (0.0, True)):
        steep = forecast()
        steep.vertical_speed[:] = speed
        steep.tilt_deg[spike:spike + 2] = L.late_tilt_deg + 1.0
        timing = TouchdownTiming(config)
        timing.theta(0, L.decision_height_m, 0.2, steep, 41)
        assert timing.committed == commits

