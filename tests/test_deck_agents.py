"""The predicted deck in the agents: the USV measures and forecasts its pad, the UAV feeds the
forecast and its touchdown timing into the vertical problems (``landing.deck: predicted``)."""

from __future__ import annotations

import numpy as np
import pytest

from dmpc_codegen.agents import UAVMeasurement, make_agent
from dmpc_codegen.agents.deck import DECK_THETA, forecast_horizon
from dmpc_codegen.agents.guard import StaleGuard
from dmpc_codegen.agents.messages import StateMessage, TrajectoryMessage
from dmpc_codegen.backends import solver_factory
from dmpc_codegen.config import load_config
from dmpc_codegen.estimation.deck import DeckForecast
from dmpc_codegen.plants import USVPlant

from .helpers.recording import recording_solvers

BASE = load_config("configs/scenarios/sea_state_3.yaml").with_overrides(
    {"horizon": 10, "outer_horizon": 15, "inner_horizon": 8})
PREDICTED = BASE.with_overrides({"landing.deck": "predicted"})


def calm_forecast(step, entries, tilt=1.0, tilt_from=None, height=0.0):
    tilt_deg = np.full(entries, float(tilt))
    if tilt_from is not None:
        tilt_deg[tilt_from:] = 30.0
    return DeckForecast(np.full(entries, height), np.zeros(entries), tilt_deg,
                        np.full(entries, 0.01), np.full(entries, 0.01), np.zeros(entries),
                        PREDICTED.sample_time, True, step)


def test_only_a_predicting_usv_gets_deck_samples_and_a_history_arrives_at_once():
    assert USVPlant(BASE).measure().deck == ()
    plant = USVPlant(PREDICTED)
    for _ in range(10):
        plant.step(np.zeros(2))
    sensor = PREDICTED.world.sensors.deck
    times = [s.time for s in plant.measure().deck]
    assert times and max(times) <= 10 * PREDICTED.sample_time - sensor.latency_s + 1e-9
    history = USVPlant(PREDICTED.with_overrides({"world.sensors.deck.history_s": 2.0}))
    first = [s.time for s in history.measure().deck]
    assert first[0] == pytest.approx(-2.0) and len(first) == int(2.0 * sensor.rate_hz) - 2


@pytest.mark.parametrize("algorithm", ["distributed", "cascade", "centralized"])
def test_each_usv_agent_attaches_its_forecast_and_only_with_predicted(algorithm):
    sensed = PREDICTED.with_overrides({"world.sensors.deck.history_s": 1.0})
    for config, on in ((BASE, False), (sensed, True)):
        usv = make_agent("usv", config, solver_factory("python", config), algorithm)
        plant = USVPlant(config)
        out = usv.step(0, plant.measure(), [])
        message = out.outbox[0]
        assert isinstance(message, TrajectoryMessage if algorithm != "centralized" else StateMessage)
        if not on:
            assert message.deck is None
            continue
        assert message.deck.valid_from_step == 0
        assert message.deck.horizon == forecast_horizon(config, algorithm)
        usv.close()


def test_the_uav_feeds_the_newest_forecast_shifted_to_its_step_into_problem_2():
    solvers, recorders = recording_solvers(PREDICTED)
    uav = make_agent("uav", PREDICTED, solvers, "distributed")
    n = forecast_horizon(PREDICTED, "distributed") + 1
    old = calm_forecast(3, n, height=9.0)
    new = DeckForecast(np.arange(n) * 0.01, np.full(n, 0.2), np.ones(n), np.full(n, 0.02),
                       np.full(n, 0.01), np.zeros(n), PREDICTED.sample_time, True, 5)
    plan = np.tile([0.0, 0.0, 0.0, 0.0], (11, 1))
    inbox = [TrajectoryMessage("usv", 5, plan, deck=new), TrajectoryMessage("usv", 3, plan, deck=old)]
    out = uav.step(6, UAVMeasurement(np.zeros(4), np.array([2.0, 0.0])), inbox)
    theta = recorders["vertical"].thetas[-1]
    np.testing.assert_allclose(theta["pad"][:, 0], new.height[1:12])  # one step after it was sent
    np.testing.assert_allclose(theta["pad"][:, 1], 0.2)
    np.testing.assert_allclose(theta["pad_margin"], PREDICTED.landing.band_sigmas * 0.02)
    np.testing.assert_allclose(theta["floor"], PREDICTED.landing.decision_height_m)
    assert out.info["deck_floor"] == PREDICTED.landing.decision_height_m
    assert out.info["deck_pad_z"] == pytest.approx(new.height[1])


def test_a_go_around_climbs_back_to_the_decision_height():
    """Committed at 0.3 m, the revised forecast shows a steep deck at contact: the floor goes
    back to h_dec and problem (2) climbs to it."""
    uav = make_agent("uav", PREDICTED, solver_factory("python", PREDICTED), "distributed")
    n = forecast_horizon(PREDICTED, "distributed") + 1
    plan = np.zeros((11, 4))
    here = UAVMeasurement(np.zeros(4), np.array([PREDICTED.landing.decision_height_m, 0.0]))
    out = uav.step(1, here, [TrajectoryMessage("usv", 0, plan, deck=calm_forecast(0, n))])
    assert uav.deck.timing.committed and out.info["deck_floor"] == 0.0
    low = UAVMeasurement(np.zeros(4), np.array([0.3, -0.3]))
    revised = calm_forecast(1, n, tilt_from=0)
    out = uav.step(2, low, [TrajectoryMessage("usv", 1, plan, deck=revised)])
    assert uav.counters()["go_arounds"] == 1 and not uav.deck.timing.committed
    assert out.command[2] > 0  # w_cmd: climbing
    heights = uav.vertical.previous.x[:, 0]  # the plan climbs towards h_dec (0.5 s ahead)
    assert heights[-1] > 0.3 + 0.05 and np.all(np.diff(heights[2:]) > 0)


def test_the_stale_plan_guard_solves_with_the_agents_deck_fields():
    solvers = solver_factory("python", PREDICTED)
    uav = make_agent("uav", PREDICTED, solvers, "distributed")
    guard = StaleGuard(PREDICTED, solvers, "distributed", after_steps=2)
    n = forecast_horizon(PREDICTED, "distributed") + 1
    measured = UAVMeasurement(np.zeros(4), np.array([0.6, 0.0]))
    out = uav.step(1, measured, [TrajectoryMessage("usv", 0, np.zeros((11, 4)),
                                                   deck=calm_forecast(0, n, height=0.5))])
    assert DECK_THETA in out.info
    guarded, active = guard(10, measured, out, 0)
    assert active and not guarded.no_plan
    assert guarded.command[2] > 0  # climbs towards the safe height h_s


@pytest.mark.slow
def test_a_sea_state_3_landing_with_the_predicted_deck_is_soft_and_safe():
    from dmpc_codegen.sim.simulator import simulate
    config = load_config("configs/scenarios/sea_state_3.yaml").with_overrides(
        {"horizon": 40, "landing.deck": "predicted", "world.sensors.deck.history_s": 30.0})
    summary = simulate(config, "distributed").summary
    assert summary["landed"] and summary["touchdown_outcome"] == "landed"
    assert summary["touchdown_relative_speed_mps"] <= 0.5
    assert summary["safety_violation_steps"] == 0
    assert summary["deck_commits"] >= 1 and summary["go_arounds"] is not None


def test_the_vertical_disturbance_estimate_does_not_take_the_predicted_decks_heave_for_one():
    """A UAV holding its altitude over a heaving pad: its measured [h, ḣ] swings with the
    pad, but its own vertical state does not move; with the forecast the observer sees the
    latter and estimates no disturbance (the problems already plan relative to the pad)."""
    from dmpc_codegen.agents.deck import ReceivedDeck
    from dmpc_codegen.agents.disturbance import OwnDisturbance
    config = PREDICTED.with_overrides({"estimation.disturbance": "on",
                                       "estimation.disturbance_sigma_mps2": 1.2,
                                       "landing.observe_own_vertical": True})
    dt, amplitude, omega = config.sample_time, 0.5, 1.5
    t = np.arange(400) * dt
    pad, pad_w = amplitude * np.sin(omega * t), amplitude * omega * np.cos(omega * t)
    deck, fed, raw = ReceivedDeck(config), OwnDisturbance(config, ("v",)), OwnDisturbance(config, ("v",))
    peaks = {"fed": 0.0, "raw": 0.0}
    for k in range(len(t) - 30):
        deck.receive([TrajectoryMessage("usv", k, np.zeros((1, 4)), deck=DeckForecast(
            pad[k:k + 30], pad_w[k:k + 30], np.zeros(30), np.full(30, 0.01),
            np.full(30, 0.01), np.zeros(30), dt, True, k))])
        x_v = np.array([2.0 - pad[k], -pad_w[k]])  # at 2 m, at rest: h and ḣ swing with the pad
        np.testing.assert_allclose(deck.own_vertical(k, x_v), [2.0, 0.0], atol=1e-12)
        for name, observer, state in (("fed", fed, deck.own_vertical(k, x_v)), ("raw", raw, x_v)):
            observer.update({"v": state})
            observer.applied(np.zeros(3))
            if k > 100:
                peaks[name] = max(peaks[name], float(np.abs(observer.value["v"]).max()))
    assert peaks["fed"] < 1e-6  # nothing to explain
    assert peaks["raw"] > 0.3 * amplitude * omega ** 2  # the pad's acceleration, read as wind


def test_without_a_usable_forecast_or_the_key_the_observer_takes_the_measured_state():
    from dmpc_codegen.agents.deck import ReceivedDeck
    x_v = np.array([1.5, -0.2])
    own = PREDICTED.with_overrides({"landing.observe_own_vertical": True,
                                 "estimation.disturbance": "on"})
    np.testing.assert_array_equal(ReceivedDeck(own).own_vertical(0, x_v), x_v)  # no forecast
    for config in (BASE, PREDICTED):  # the deck fixed; the key off (default)
        deck = ReceivedDeck(config)
        deck.receive([TrajectoryMessage("usv", 0, np.zeros((1, 4)),
                                        deck=calm_forecast(0, 30, height=0.4))])
        np.testing.assert_array_equal(deck.own_vertical(0, x_v), x_v)
    deck = ReceivedDeck(own)
    deck.receive([TrajectoryMessage("usv", 0, np.zeros((1, 4)),
                                    deck=calm_forecast(0, 30, height=0.4))])
    np.testing.assert_allclose(deck.own_vertical(0, x_v), [1.9, -0.2])


def test_observing_the_own_vertical_state_needs_the_disturbance_estimate():
    from dmpc_codegen.errors import ConfigError
    with pytest.raises(ConfigError, match=r"^landing\.observe_own_vertical: needs estimation\."
                                          r"disturbance: on.*got estimation\.disturbance: off$"):
        PREDICTED.with_overrides({"landing.observe_own_vertical": True,
                                  "estimation.disturbance": "off"})
