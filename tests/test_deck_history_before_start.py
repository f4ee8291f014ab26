"""A deployed USV feeds its deck history to its predictor before step 0 (``landing.deck:
predicted``), during the waits of the start, so that step 0 costs a normal step: its step-0
message already carries a converged forecast, and its step-0 reading holds only the samples
of that step's own period.

The reference is the deck sensor's own schedule (:mod:`dmpc_codegen.world.deck_sensor`):
sample j at j / rate_hz from −history_s on, delivered latency_s later.
"""

from __future__ import annotations

import math

import numpy as np

from dmpc_codegen.config import load_config
from dmpc_codegen.estimation.deck import DeckPredictor
from dmpc_codegen.plants import simulated_vehicle
from dmpc_codegen.roles import Role
from dmpc_codegen.world.deck_sensor import run_deck_sensor
from dmpc_codegen.world.vehicles import run_sea

from .helpers.deployed import fly_lockstep
from .test_mavlink_deck import CONFIG as MAVLINK_CONFIG
from .test_mavlink_deck import RATE_HZ, _deck, _feed

SMALL = {"horizon": 20, "outer_horizon": 20, "inner_horizon": 10, "duration_s": 0.2,
         "world.sensors.deck.history_s": 30.0}


class Recorder:
    """The USV agent, keeping each step's measurement record and outbox."""

    def __init__(self, agent):
        self.agent, self.steps = agent, {}

    def __getattr__(self, name):
        return getattr(self.agent, name)

    def step(self, step, measured, inbox):
        out = self.agent.step(step, measured, inbox)
        self.steps[step] = (measured, out.outbox)
        return out


def _arrivals(config, before: float) -> int:
    """How many deck samples the sensor has delivered by ``before`` (its own schedule)."""
    s = config.world.sensors.deck
    first = -math.floor(s.history_s * s.rate_hz + 1e-9)
    return math.floor((before - s.latency_s + 1e-9) * s.rate_hz) - first + 1


def test_a_deployed_usv_ingests_its_deck_history_before_step_0_and_sends_a_converged_forecast(
        tmp_path):
    config = load_config("configs/scenarios/sea_state_3_deck.yaml").with_overrides(SMALL)
    recorders = {}

    def wrap(role, agent):
        recorders[role] = Recorder(agent)
        return recorders[role]
    logs = fly_lockstep(config, "distributed", tmp_path, wrap_agent=wrap)
    usv = recorders[Role.USV]
    ts, latency = config.sample_time, config.world.sensors.deck.latency_s
    before = _arrivals(config, -ts)
    assert before > 1000  # 30 s of history
    measured, outbox = usv.steps[0]
    arrivals = np.array([s.time for s in measured.deck]) + latency
    assert len(arrivals) == _arrivals(config, 0.0) - before > 0
    assert np.all((arrivals > -ts) & (arrivals <= 1e-9))  # step 0's own period only
    assert logs[Role.USV][2]["deck_samples_before_start"] == before
    (message,) = outbox
    assert message.deck.converged and message.deck.valid_from_step == 0
    # The forecast is the one the whole history read at once at step 0 gives.
    predictor = DeckPredictor(config.landing.deck_predictor, config.world.sensors.deck)
    predictor.update(run_deck_sensor(config, config.world).read(0.0))
    want = predictor.forecast(0, 0.0, len(message.deck.height) - 1, ts)
    np.testing.assert_array_equal(message.deck.height, want.height)
    np.testing.assert_array_equal(message.deck.vertical_speed, want.vertical_speed)


def test_a_simulated_usv_hands_out_its_deck_backlog_in_chunks_in_the_sensors_order():
    config = load_config("configs/scenarios/sea_state_3_deck.yaml").with_overrides(SMALL)
    usv = simulated_vehicle(Role.USV, config)
    chunks = []
    while chunk := usv.deck_backlog(None, 25):
        chunks.append(chunk)
    assert max(map(len, chunks)) == 25
    backlog = [s for chunk in chunks for s in chunk]
    assert len(backlog) == _arrivals(config, -config.sample_time)
    step0 = list(usv.read_state(0).deck)
    assert backlog + step0 == run_deck_sensor(config, config.world).read(0.0)


def test_a_mavlink_usvs_kept_deck_samples_are_delivered_before_the_start_on_the_runs_clock():
    """A sample received at link time ``now`` is at ``run_time`` on the run's clock, less its
    delay: chunks taken before the start carry the times step 0 alone would have given."""
    sea, _ = run_sea(MAVLINK_CONFIG, MAVLINK_CONFIG.world)
    count = int(5 * RATE_HZ)
    early, late = _deck({}), _deck({})
    last = _feed(early, sea, 1000, count, burst=5)
    _feed(late, sea, 1000, count, burst=5)
    start = 0.3  # the start was agreed 0.3 s before step 0
    chunks = []
    while chunk := early.backlog(-start, last + 0.005, 40):
        chunks.append(chunk)
    assert max(map(len, chunks)) == 40 and early.delivered == count
    at_step0 = late.take(0, MAVLINK_CONFIG.sample_time, last + 0.005 + start)
    np.testing.assert_allclose([s.time for c in chunks for s in c],
                               [s.time for s in at_step0], atol=1e-9)
    assert early.take(0, MAVLINK_CONFIG.sample_time, last + 0.305) == ()
