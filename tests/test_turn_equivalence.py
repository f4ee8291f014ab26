"""A deployed pair and ``simulate`` run the same agent turn: their rows are identical.

Both deployed agents (``AgentRunner``, the handshake, the wire codec, fault injection at the
sender) run over an in-memory transport on a fake clock that lets them take turns, so each
sees the other's step-k frames at step k + 1, as the simulator's links deliver them. Every
row field both write (state, command, guard, link) must be equal, bit for bit, at every step;
so must the plans, to the log's precision, and the message counts.
"""

from __future__ import annotations

import numpy as np
import pytest

from dmpc_codegen.config import load_config
from dmpc_codegen.deploy.log import PLAN_DECIMALS
from dmpc_codegen.plants import StopReason
from dmpc_codegen.roles import ROLES, Role
from dmpc_codegen.sim.simulator import simulate

from .helpers.deployed import fly_lockstep

SMALL = {"horizon": 20, "outer_horizon": 20, "inner_horizon": 10, "duration_s": 15.0}
DROPOUT = {"comms": {"dropouts": [{"start_s": 2.0, "duration_s": 1.5}]},
           "safety": {"stale_guard_s": 0.5}}


def _config(dropout: bool):
    return load_config("configs/scenarios/nominal.yaml").with_overrides(
        {**SMALL, **(DROPOUT if dropout else {})})


def _fields(role: Role, guarded: bool) -> tuple[str, ...]:
    return role.spec.command_names + (("guard",) if guarded else ()) + ("t", "link_down")


def test_in_a_noisy_world_a_deployed_pair_stops_on_contact_as_the_simulation(tmp_path):
    # Sea state 3 with a Kalman-filtered RTK fix: the estimate is centimetres off the truth,
    # so the deployed UAV used to stop where its estimate said touchdown, not on contact.
    config = load_config("configs/scenarios/sea_state_3.yaml").with_overrides(SMALL)
    sim = simulate(config, "distributed")
    logs = fly_lockstep(config, "distributed", tmp_path)
    last = len(sim.rows) - 1
    for role in ROLES:
        rows = logs[role][0]
        for k, expected in enumerate(sim.rows[:last]):
            truth = rows[k]["truth"]
            assert {n: truth[n] for n in role.spec.state_names} == \
                {n: expected[n] for n in role.spec.state_names}, (role, k)
            commands = role.spec.command_names
            assert {n: rows[k][n] for n in commands} == {n: expected[n] for n in commands}
    uav_rows, _, footer = logs[Role.UAV]
    assert max(uav_rows) == last and footer["stop_reason"] == StopReason.LANDED
    assert uav_rows[last]["truth"]["uav_h"] == sim.rows[last]["uav_h"] <= config.landing_tolerance_m
    assert any(r["uav_h"] != r["truth"]["uav_h"] for r in uav_rows.values())  # noisy indeed


@pytest.mark.parametrize("dropout", [False, True], ids=["nominal", "dropout"])
@pytest.mark.parametrize("algorithm", ["centralized", "distributed", "cascade"])
def test_a_deployed_pair_writes_the_rows_of_the_simulation(tmp_path, algorithm, dropout):
    config = _config(dropout)
    sim = simulate(config, algorithm)
    logs = fly_lockstep(config, algorithm, tmp_path)
    last = len(sim.rows) - 1  # the final row: the state the run ended in, no command
    assert sim.summary["landed"]
    for role in ROLES:
        rows, plans, footer = logs[role]
        guarded = role.lands and dropout
        for k, expected in enumerate(sim.rows):
            got = rows[k]
            names = role.spec.state_names + (_fields(role, guarded) if k < last else ())
            assert {n: got[n] for n in names} == {n: expected[n] for n in names}, (role, k)
        # The UAV stops where the simulation did, on the same touchdown; the USV on its BYE.
        if role.lands:
            assert max(rows) == last and footer["stop_reason"] == StopReason.LANDED
        else:
            assert max(rows) <= last + 1 and footer["stop_reason"] == StopReason.PEER_LANDED
        sent = sum(rows[k].get("tx", 0) for k in range(last))
        link = sim.counters["uav_to_usv" if role.lands else "usv_to_uav"]
        assert sent == link["sent"] - link["lost"]
        assert footer["no_plan_holds"] == 0 and footer["guard_steps"] == (
            sim.counters["uav"]["guard_steps"] if role.lands else 0)
        series = (sim.plans or {}).get(role)
        steps = [p["step"] for p in plans if p["step"] < last]
        assert steps == (series.step if series else [])
        for p, points in zip(plans, series.points if series else []):
            logged = np.array([[np.nan if v is None else v for v in q] for q in p["xyz"]])
            assert np.allclose(logged, points, atol=10.0 ** -PLAN_DECIMALS, equal_nan=True)
    if dropout:  # the break was felt: the guard held the UAV up
        assert sim.counters["uav"]["guard_steps"] > 0
        assert sim.counters["uav_to_usv"]["lost"] > 0


@pytest.mark.slow
def test_a_deployed_pair_with_the_predicted_deck_flies_the_rows_of_the_simulation(tmp_path):
    """The USV's forecast travels in the wire's float64 deck block: the deployed UAV times
    its touchdown on the very forecast the simulated one got."""
    config = load_config("configs/scenarios/sea_state_3.yaml").with_overrides(
        {**SMALL, "landing.deck": "predicted", "world.sensors.deck.history_s": 30.0})
    sim = simulate(config, "distributed")
    logs = fly_lockstep(config, "distributed", tmp_path)
    rows = logs[Role.UAV][0]
    last = len(sim.rows) - 1
    assert any(r["deck_pad_z"] != 0.0 for r in sim.rows[:last])  # a usable forecast arrived
    for k, expected in enumerate(sim.rows[:last]):
        names = Role.UAV.spec.command_names + ("deck_floor", "deck_pad_z")
        assert {n: rows[k][n] for n in names} == {n: expected[n] for n in names}, k
    assert max(rows) == last  # the UAV stops where the simulation did
