"""A deployed UAV without a fresh deck forecast (``landing.deck: predicted``): it flies the
paper's problems above the decision height and never commits to the deck below it.

Both deployed agents on the lock-step clock (:mod:`.helpers.deployed`) in sea state 3 with
30 s of deck history, where ``simulate`` lands in 13.1 s; the USV's forecast is missing from
its messages because its vehicle sends no deck samples (a MAVLink USV), or because its link
stops carrying the forecast mid-run (a stale forecast).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dmpc_codegen.agents.touchdown_window import FORECAST_MAX_AGE_S
from dmpc_codegen.config import load_config
from dmpc_codegen.plants import StopReason, simulated_vehicle
from dmpc_codegen.problems.deck import touchdown_row
from dmpc_codegen.roles import Role
from dmpc_codegen.sim.simulator import simulate

from .helpers.deployed import fly_lockstep

SMALL = {"horizon": 20, "outer_horizon": 20, "inner_horizon": 10, "duration_s": 16.0}
TRACKING_M = 0.1
"""How far below the decision height above the true pad the UAV may dip: without a forecast it
plans the pad at rest and follows the heave (σ 0.36 m/s at sea state 3) through its measured
height only, a step or two late (measured: 0.06 m)."""


def _config():
    return load_config("configs/scenarios/sea_state_3_deck.yaml").with_overrides(SMALL)


class ForecastDropped:
    """A USV agent whose messages lose their deck forecast from step ``start`` on."""

    def __init__(self, agent, start: int):
        self.agent, self.start = agent, start

    def __getattr__(self, name):
        return getattr(self.agent, name)

    def step(self, step, measured, inbox):
        out = self.agent.step(step, measured, inbox)
        if step >= self.start:
            out.outbox = [dataclasses.replace(m, deck=None) for m in out.outbox]
        return out


def _check_held_above_decision_height(config, logs, simulated) -> None:
    """No commit, no landing in a run where ``simulate`` lands; the true height above the
    pad never far below the decision height."""
    assert simulated.summary["landed"]
    rows, _, footer = logs[Role.UAV]
    assert footer["stop_reason"] == StopReason.DURATION
    assert footer["agent"]["deck_commits"] == 0 and footer["agent"]["go_arounds"] == 0
    assert footer["agent"]["deck_wait_steps"] > 0  # it did reach the pad and wait there
    steps = sorted(rows)[:-1]
    assert min(rows[k]["deck_floor"] for k in steps) >= config.landing.decision_height_m
    height = min(rows[k]["truth"]["uav_h"] for k in steps)
    assert height >= config.landing.decision_height_m - TRACKING_M


@pytest.mark.slow
def test_a_deployed_uav_whose_usv_senses_no_deck_flies_the_paper_and_holds_the_decision_height(
        tmp_path):
    config = _config()
    usv = simulated_vehicle(Role.USV, config)
    usv.plant.deck_sensor = None  # a MAVLink USV: no deck samples, so never a forecast
    logs = fly_lockstep(config, "distributed", tmp_path, vehicles={Role.USV: usv})
    _check_held_above_decision_height(config, logs, simulate(config, "distributed"))
    # Until it first comes over the pad (and its floor starts to matter) the UAV flies the
    # paper's problem (2), landing.deck: fixed, command for command — with the landing's
    # touchdown row (landing.touchdown_k_l / touchdown_closing_mps) in place of its own.
    k_l, w_min_land = touchdown_row(config)
    paper = simulate(config.with_overrides({
        "landing.deck": "fixed", "uav.vertical.k_l": k_l,
        "uav.vertical.w_min_land": w_min_land}), "distributed").rows
    over_pad = next(k for k, r in enumerate(paper) if r["d"] < config.safety.d_l)
    rows = logs[Role.UAV][0]
    for k in range(over_pad):
        names = Role.UAV.spec.command_names
        assert {n: rows[k][n] for n in names} == {n: paper[k][n] for n in names}, k


@pytest.mark.slow
def test_a_deployed_uav_whose_forecast_goes_stale_while_waiting_never_commits(tmp_path):
    config = _config()
    simulated = simulate(config, "distributed")
    commit = next(k for k, r in enumerate(simulated.rows) if r["deck_floor"] == 0.0)
    # From 35 steps before the simulated commit the USV's messages carry no forecast: the
    # UAV's last one is too old (FORECAST_MAX_AGE_S) when the simulated UAV committed.
    age_steps = int(np.ceil(FORECAST_MAX_AGE_S / config.sample_time))
    start = commit - age_steps - 15
    assert simulated.rows[start]["d"] < config.safety.d_l  # it waits over the pad by then
    logs = fly_lockstep(config, "distributed", tmp_path,
                        wrap_agent=lambda role, agent: agent if role.lands
                        else ForecastDropped(agent, start))
    _check_held_above_decision_height(config, logs, simulated)
    rows = logs[Role.UAV][0]
    # The forecast travelled until it was dropped, and was no longer used once stale.
    assert all(rows[k]["deck_pad_z"] != 0.0 for k in range(10, start))
    assert all(rows[k]["deck_pad_z"] == 0.0 for k in sorted(rows)[start + age_steps + 2:-1])
