"""A MAVLink USV measures its deck: ATTITUDE + LOCAL_POSITION_NED of its autopilot become deck
samples at the pad (``landing.deck: predicted``), checked like the state before use.

The reference is the world's sea (:mod:`dmpc_codegen.world.sea`): its pad height and speed
at the lever arm, and its roll and pitch, at each message's instant.
"""

from __future__ import annotations

import threading
import time
from types import SimpleNamespace

import numpy as np
import pytest

from dmpc_codegen.config import load_config
from dmpc_codegen.estimation.deck import DeckMeasurement, DeckPredictor, history_needed_s
from dmpc_codegen.mavlink.autopilot_sim import SimAutopilot
from dmpc_codegen.mavlink.deck import AutopilotDeck
from dmpc_codegen.mavlink.link import MavlinkError, MavlinkLink
from dmpc_codegen.mavlink.plausibility import Reject
from dmpc_codegen.mavlink.vehicle import MavlinkVehicle
from dmpc_codegen.measurement import USVMeasurement
from dmpc_codegen.world.vehicles import run_sea

from .helpers.net import free_port

LEVER_ARM = [1.5, -0.6, 0.4]
CONFIG = load_config("configs/scenarios/sea_state_3_deck.yaml").with_overrides(
    {"world.sea.pad_lever_arm_m": LEVER_ARM})
RATE_HZ = CONFIG.world.sensors.deck.rate_hz
LATENCY_S = 0.004


def _boat(sea, t_ms: int) -> tuple:
    """(LOCAL_POSITION_NED z, vz; ATTITUDE message) of a boat's IMU at its centre of motion,
    as an autopilot reports them (NED, body FRD; rates by a central difference)."""
    t, e = t_ms / 1000.0, 1e-6
    d = sea.deck(np.array([t - e, t, t + e]))

    def rate(v):
        return (v[2] - v[0]) / (2 * e)
    attitude = SimpleNamespace(time_boot_ms=t_ms, roll=d.roll[1], pitch=-d.pitch[1],
                               rollspeed=rate(d.roll), pitchspeed=-rate(d.pitch))
    return -d.heave[1], -rate(d.heave), attitude


def _feed(deck: AutopilotDeck, sea, first_ms: int, count: int, burst: int = 3) -> float:
    """``count`` samples at the deck rate from ``first_ms``, in bursts of ``burst`` positions
    then their attitudes (as an autopilot that sends per control step); the last receipt."""
    period_ms = int(1000 / RATE_HZ)
    stamps = first_ms + period_ms * np.arange(count)
    now = 0.0
    for chunk in np.array_split(stamps, max(count // burst, 1)):
        now = int(chunk[-1]) / 1000.0 + LATENCY_S
        boats = [_boat(sea, int(ms)) for ms in chunk]
        for ms, (z, vz, _) in zip(chunk, boats):
            deck.position(int(ms), z, vz, now)
        for _, _, attitude in boats:
            deck.attitude(attitude, now)
    return now


def _deck(rejected: dict) -> AutopilotDeck:
    def reject(what, detail):
        rejected[what] = rejected.get(what, 0) + 1
    return AutopilotDeck(LEVER_ARM, 0.0, RATE_HZ, 3000, reject)


def test_autopilot_attitude_and_heave_are_the_seas_pad_at_the_lever_arm():
    sea, _ = run_sea(CONFIG, CONFIG.world)
    rejected: dict = {}
    deck = _deck(rejected)
    last = _feed(deck, sea, 1000, 60)
    read_at = last + 0.01  # step 7 read 10 ms after the last message arrived
    samples = deck.take(7, CONFIG.sample_time, read_at)
    assert len(samples) == 60 and not rejected
    stamps = 1.0 + np.arange(60) / RATE_HZ
    d = sea.deck(stamps)
    got = np.array([s.values() for s in samples])
    want = np.column_stack([d.pad_height, d.pad_vertical_speed, d.roll, d.pitch])
    np.testing.assert_allclose(got, want, atol=1e-7)
    # On the run's clock: measured (read_at − stamp − latency) before step 7 was read.
    times = np.array([s.time for s in samples])
    np.testing.assert_allclose(times, 7 * CONFIG.sample_time - (read_at - stamps - LATENCY_S),
                               atol=1e-9)
    assert deck.take(8, CONFIG.sample_time, read_at + 0.05) == ()  # each delivered once


@pytest.mark.parametrize("bad, reason", [
    ({"roll": float("nan")}, f"ATTITUDE: {Reject.NON_FINITE}"),
    ({"pitch": np.radians(60.0)}, f"ATTITUDE: {Reject.OUT_OF_RANGE}"),
    ({"rollspeed": 1e3}, f"ATTITUDE: {Reject.OUT_OF_RANGE}"),
    ({"z": -40.0}, f"deck: {Reject.JUMP}"),
    ({"time_boot_ms": -20}, "deck: not newer"),
])
def test_an_implausible_deck_message_is_refused_by_reason_and_never_delivered(bad, reason):
    sea, _ = run_sea(CONFIG, CONFIG.world)
    rejected: dict = {}
    deck = _deck(rejected)
    now = _feed(deck, sea, 1000, 10)
    t_ms = 1000 + 10 * int(1000 / RATE_HZ) + bad.pop("time_boot_ms", 0)
    z, vz, attitude = _boat(sea, t_ms)
    z = bad.pop("z", z)
    for name, value in bad.items():
        setattr(attitude, name, value)
    deck.position(t_ms, z, vz, now + 0.02)
    deck.attitude(attitude, now + 0.02)
    assert rejected == {reason: 1}
    assert len(deck.take(0, CONFIG.sample_time, now + 0.03)) == 10


def test_deck_samples_heard_before_the_start_converge_the_predictor_at_step_0():
    """The deployed USV's deck history is the time its agent waited: 25 s of its autopilot's
    messages before step 0 converge the predictor at step 0, to the forecast the sea's own
    pad samples at those instants give."""
    sea, _ = run_sea(CONFIG, CONFIG.world)
    deck = _deck({})
    count = int(25 * RATE_HZ)
    last = _feed(deck, sea, 1000, count, burst=5)
    samples = deck.take(0, CONFIG.sample_time, last + 0.005)
    assert len(samples) == count and samples[-1].time < 0.0
    # Step 0 is read 5 ms after the last message arrived, LATENCY_S after it was stamped.
    stamps = (1000 + np.arange(count) * 1000 / RATE_HZ) / 1000.0
    d = sea.deck(stamps)
    own = [DeckMeasurement(t - stamps[-1] - 0.005, *v)
           for t, *v in zip(stamps, d.pad_height, d.pad_vertical_speed, d.roll, d.pitch)]
    forecasts = []
    for delivered in (samples, own):
        predictor = DeckPredictor(CONFIG.landing.deck_predictor, CONFIG.world.sensors.deck)
        predictor.update(delivered)
        forecasts.append(predictor.forecast(0, 0.0, 20, CONFIG.sample_time))
    assert forecasts[0].converged
    np.testing.assert_allclose(forecasts[0].height, forecasts[1].height, atol=1e-5)
    np.testing.assert_allclose(forecasts[0].tilt_deg, forecasts[1].tilt_deg, atol=1e-4)


def test_a_mavlink_usv_reads_its_deck_from_the_simulated_autopilot():
    port = free_port()
    sim = SimAutopilot("usv", CONFIG, f"udpout:127.0.0.1:{port}")
    done = threading.Event()
    thread = threading.Thread(target=sim.run, args=(30.0, done.is_set), daemon=True)
    thread.start()
    vehicle = MavlinkVehicle("usv", CONFIG, MavlinkLink(f"udpin:127.0.0.1:{port}"))
    try:
        vehicle.start()
        vehicle.standby()
        assert vehicle.read_state(-1).deck == ()  # the handshake's start state keeps them
        time.sleep(0.5)
        vehicle.standby()
        measured = vehicle.read_state(0)
    finally:
        done.set()
        thread.join(5)
        sim.close()
        vehicle.link.close()
    assert isinstance(measured, USVMeasurement) and len(measured.deck) >= 0.5 * RATE_HZ / 2
    # Each sample is the sea's pad at its autopilot stamp (float32 fields), at the deck rate
    # once it was asked for (a loaded machine may stall the autopilot's loop: a longer gap,
    # after which it resumes one sample period before the stalled loop's time, off the grid).
    sea, _ = run_sea(CONFIG, CONFIG.world)
    stamps = np.array([s.time for s in measured.deck]) - vehicle.deck.run_offset_s
    periods = np.diff(stamps)[-10:] * RATE_HZ
    assert np.all(periods >= 1.0 - 1e-6), periods
    assert np.median(periods) == pytest.approx(1.0)
    d = sea.deck(stamps)
    want = np.column_stack([d.pad_height, d.pad_vertical_speed, d.roll, d.pitch])
    np.testing.assert_allclose([s.values() for s in measured.deck], want, atol=1e-6)
    assert vehicle.counters()["deck_samples"] == len(measured.deck)


def test_two_simulated_autopilots_given_one_sea_epoch_ride_one_sea():
    """vehicle-sim --sea-epoch: a USV booted 20 s and a UAV booted 31.5 s after the epoch are
    at those times of one sea, so the UAV's height is above the pad the USV measures."""
    epoch = 1.7e9
    sims = {role: SimAutopilot(role, CONFIG, f"udpout:127.0.0.1:{free_port()}",
                               sea_epoch=epoch, wall=lambda t=t: epoch + t)
            for role, t in (("usv", 20.0), ("uav", 31.5))}
    try:
        sea, _ = run_sea(CONFIG, CONFIG.world)
        assert sims["usv"].vehicle.plant.world.steps * CONFIG.sample_time == pytest.approx(20.0)
        uav = sims["uav"].vehicle.true_state()
        assert uav.altitude - uav.x_v[0] == pytest.approx(float(sea.deck(31.5).pad_height))
        with pytest.raises(MavlinkError, match="^--sea-epoch: must be a Unix time within the "
                                               "last day, got"):
            SimAutopilot("usv", CONFIG, "udpout:127.0.0.1:9", sea_epoch=epoch + 60.0,
                         wall=lambda: epoch)
    finally:
        for sim in sims.values():
            sim.close()


def _kept(config, wait_s: float) -> tuple:
    """The deck samples a MAVLink USV of ``config`` hands its predictor after a ``wait_s`` wait."""
    vehicle = MavlinkVehicle("usv", config, SimpleNamespace())  # the link is not used here
    sea, _ = run_sea(config, config.world)
    last = _feed(vehicle.deck, sea, 1000, int(wait_s * RATE_HZ), burst=5)
    return vehicle.deck.take(0, config.sample_time, last)


def test_a_mavlink_usv_keeps_what_its_regression_predictor_needs_to_fit_every_lead():
    """Was: 25 s (the oscillators' warm-up and one re-identification) whatever the method;
    the regression's long model has fitted none of its leads then."""
    config = CONFIG.with_overrides({"world.sensors.deck.history_s": 0.0})
    assert config.landing.deck_predictor.method == "regression"
    samples = _kept(config, 100.0)
    span = samples[-1].time - samples[0].time
    # The newest part of the wait, not all of it: what the regression needs, to a sample.
    assert span == pytest.approx(history_needed_s(config.landing.deck_predictor),
                                 abs=1.0 / RATE_HZ)
    assert span < 90.0
    predictor = DeckPredictor(config.landing.deck_predictor, config.world.sensors.deck)
    predictor.update(samples)
    for models in predictor.core.models:  # (height, rate) and (roll, pitch): the long model
        assert models[-1].valid.all()


def test_a_mavlink_usv_keeps_the_oscillators_warmup_and_one_reidentification():
    """With the oscillators (and no scenario history) a 40 s wait keeps 25 s."""
    config = CONFIG.with_overrides({"world.sensors.deck.history_s": 0.0,
                                    "landing.deck_predictor.method": "oscillators"})
    samples = _kept(config, 40.0)
    predictor = config.landing.deck_predictor
    kept_s = predictor.warmup_s + predictor.reidentify_every_s
    assert len(samples) == int(kept_s * RATE_HZ) + 1
    assert samples[-1].time - samples[0].time == pytest.approx(kept_s)


def test_a_mavlink_usv_keeps_the_scenarios_deck_history_when_it_sets_one():
    """world.sensors.deck.history_s: the deployed USV starts from what `simulate` gives."""
    assert CONFIG.world.sensors.deck.history_s == 30.0
    samples = _kept(CONFIG, 40.0)
    assert len(samples) == int(30.0 * RATE_HZ) + 1
    assert samples[-1].time - samples[0].time == pytest.approx(30.0)


def test_a_mavlink_usv_keeps_no_more_deck_history_than_its_predictor_needs():
    """A scenario's 120 s history is capped at the regression's need (its long model fitted):
    the rest would be ingested at step 0, set-points paused, past PX4's offboard timeout."""
    config = CONFIG.with_overrides({"world.sensors.deck.history_s": 120.0})
    needed = history_needed_s(config.landing.deck_predictor)
    assert needed < 120.0
    samples = _kept(config, 130.0)
    assert samples[-1].time - samples[0].time == pytest.approx(needed, abs=1.0 / RATE_HZ)
    vehicle = MavlinkVehicle("usv", config, SimpleNamespace())
    assert vehicle.notes == [f"deck history: keeps the newest {needed:.0f} s of the wait, not "
                             "world.sensors.deck.history_s 120 s (what its predictor needs; "
                             "more would be ingested at step 0)"]
    assert MavlinkVehicle("usv", CONFIG, SimpleNamespace()).notes == []  # 30 s: kept whole
