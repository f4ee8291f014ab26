"""The world in closed loop: defaults reproduce today's runs, worlds are seeded and reported."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dmpc_codegen.config import config_from_dict, load_config
from dmpc_codegen.deploy.runner import config_digest
from dmpc_codegen.plants import simulated_uav, simulated_usv
from dmpc_codegen.record.columns import ROW_NAMES, WORLD, unknown_columns
from dmpc_codegen.sim.simulator import simulate

from .helpers.cli import run_main

ROOT = Path(__file__).resolve().parents[1]
NOMINAL = "configs/scenarios/nominal.yaml"
SCENARIOS = ["calm_quadrotor_rtk", "sea_state_2", "sea_state_3", "sea_state_4", "gusts",
             "everything"]


def _short(path: str, **overrides):
    """A scenario at a small horizon (fast), with overrides."""
    return load_config(path).with_overrides({"horizon": 30, **overrides})


def test_default_world_reproduces_the_nominal_landing():
    result = simulate(load_config(NOMINAL), "distributed")
    s = result.summary
    assert s["landed"] and s["landing_time_s"] == pytest.approx(9.90)
    assert round(s["touchdown_vertical_speed_mps"], 3) == 0.146
    assert s["touchdown_relative_speed_mps"] == s["touchdown_vertical_speed_mps"]
    assert s["touchdown_outcome"] == "landed" and s["touchdown_heave_m"] == 0.0
    assert s["estimation_error_m"]["uav"]["max"] == 0.0
    explicit = load_config(NOMINAL).with_overrides({"world": {
        "uav": {"model": "linear"}, "sea": {"significant_wave_height_m": 0.0},
        "wind": {"turbulence": "none"}, "sensors": {"estimator": "none"}}})
    again = simulate(explicit, "distributed")
    keys = [k for k in result.rows[0] if not k.endswith("_ms")]
    assert [[r.get(k) for k in keys] for r in again.rows] == [[r.get(k) for k in keys]
                                                              for r in result.rows]


@pytest.mark.parametrize("name", SCENARIOS)
def test_world_scenarios_load_and_declare_their_columns(name):
    config = load_config(f"configs/scenarios/{name}.yaml")
    assert config.world.uav.model == "quadrotor"
    assert config.world.sensors.estimator == "kalman"
    rows = simulate(config.with_overrides({"horizon": 20, "outer_horizon": 20, "inner_horizon": 10,
                                           "duration_s": 0.5})).rows
    assert unknown_columns(rows) == []
    world = [c.name for c in WORLD]
    assert all(set(world) <= set(row) for row in rows[:-1])
    # The final row holds the final state; no agent measured it.
    assert set(world) - set(rows[-1]) == {"uav_est_err", "usv_est_err"}
    peak = {c: max(abs(row[c]) for row in rows[:-1]) for c in world}
    # Each column carries the part of the world the scenario configures, and only that part.
    assert peak["uav_roll"] > 0 and peak["uav_pitch"] > 0  # the quadrotor tilts to accelerate
    assert peak["uav_est_err"] > 0 and peak["usv_est_err"] > 0  # sensors + Kalman filter
    waves = config.world.sea.significant_wave_height_m > 0
    assert (peak["pad_z"] > 0, peak["pad_vz"] > 0, peak["pad_tilt"] > 0) == (waves,) * 3
    wind = any(config.world.wind.mean_mps) or config.world.wind.turbulence != "none"
    assert (peak["wind_x"] > 0) == wind


def test_wavy_run_is_deterministic_by_world_seed_and_reports_the_deck():
    base = _short("configs/scenarios/sea_state_3.yaml", duration_s=3.0)
    a, b = simulate(base), simulate(base)
    c = simulate(base.with_overrides({"world": {**base.world.model_dump(), "seed": 99}}))
    pad = [[r["pad_z"] for r in run.rows] for run in (a, b, c)]
    assert pad[0] == pad[1] and pad[0] != pad[2]
    assert [r["uav_x"] for r in a.rows] == [r["uav_x"] for r in b.rows]
    assert max(abs(z) for z in pad[0]) > 0.05
    assert set(a.rows[0]) <= set(ROW_NAMES)
    # h is measured from the moving pad: altitude − pad height
    for r in a.rows:
        assert r["uav_h"] == pytest.approx(r["uav_z"] - r["pad_z"])
    assert a.summary["world"]["sea"]["significant_wave_height_m"] == 0.9
    assert a.summary["estimation_error_m"]["uav"]["mean"] > 0


def test_touchdown_outside_the_limits_is_a_hard_landing_not_a_landing():
    config = _short(NOMINAL, world={"touchdown": {"max_relative_speed_mps": 0.01}})
    s = simulate(config, "distributed").summary
    assert s["touched_down"] and not s["landed"]
    assert s["touchdown_outcome"] == "hard_landing"
    assert s["touchdown_relative_speed_mps"] > 0.01


def test_safety_distance_is_to_the_pad_centre():
    config = _short(NOMINAL, duration_s=1.0,
                    world={"sea": {"pad_lever_arm_m": [1.5, -0.5, 0.0]}})
    row = simulate(config, "distributed").rows[0]
    # Boat heading +x (desired velocity [1, 0]): pad = centre + (1.5, −0.5).
    assert row["pad_x"] == pytest.approx(row["usv_x"] + 1.5)
    assert row["pad_y"] == pytest.approx(row["usv_y"] - 0.5)
    assert row["d"] == pytest.approx(np.hypot(row["uav_x"] - row["pad_x"],
                                              row["uav_y"] - row["pad_y"]))


def test_world_seed_joins_the_handshake_digest():
    config = load_config(NOMINAL)
    other_run_seed = config.with_overrides({"seed": 5})
    other_world_seed = config.with_overrides({"world": {"seed": 5}})
    digest = config_digest(config, "distributed")
    assert config_digest(other_run_seed, "distributed") != digest  # the run seed seeds the sea
    assert config_digest(other_world_seed, "distributed") != digest
    pinned = config.with_overrides({"world": {"seed": 1}})
    assert config_digest(pinned.with_overrides({"seed": 7}), "distributed") == config_digest(
        pinned, "distributed")


def test_deployed_simulated_vehicles_live_in_the_same_world():
    config = load_config("configs/scenarios/sea_state_3.yaml")
    uav, usv = simulated_uav(config), simulated_usv(config)
    for k in range(20):
        uav.apply(k, np.zeros(3))
        usv.apply(k, np.zeros(2))
    uav.read_state(20), usv.read_state(20)
    deck = usv.true_state().deck
    assert uav.true_state().x_v[0] == pytest.approx(uav.true_state().altitude
                                                    - float(deck.pad_height))


def test_world_keys_are_validated():
    from dmpc_codegen.errors import ConfigError
    with pytest.raises(ConfigError, match=r"world\.wind\.turbulence"):
        config_from_dict({"world": {"wind": {"turbulence": "gale"}}})
    with pytest.raises(ConfigError, match=r"world\.sensors\.rate_hz"):
        simulate(_short(NOMINAL, world={"sensors": {"rate_hz": 7.0}}), "distributed")


def test_merge_uses_the_logged_truth_and_the_pad():
    from dmpc_codegen.deploy.merge import merged_rows
    from dmpc_codegen.deploy.log import AgentLog
    from dmpc_codegen.roles import Role
    config = load_config("configs/scenarios/sea_state_3.yaml").with_overrides(
        {"world": {"sea": {"significant_wave_height_m": 0.9, "peak_period_s": 4.0,
                           "pad_lever_arm_m": [1.0, 0.0, 0.0]},
                   "sensors": {"position_sigma_m": [0.3, 0.3]}}})
    uav, usv = simulated_uav(config), simulated_usv(config)
    logs = {}
    for role, vehicle in (("uav", uav), ("usv", usv)):
        rows = [{"step": k, **Role(role).state_fields(vehicle.read_state(k)),
                 "truth": Role(role).truth_fields(vehicle.true_state())} for k in range(3)]
        logs[role] = AgentLog(Path(f"{role}.jsonl"), {}, rows, [], None)
    merged = merged_rows(logs["uav"], logs["usv"], config)
    for row, u, b in zip(merged, logs["uav"].rows, logs["usv"].rows):
        assert row["uav_h"] == u["truth"]["uav_h"] != u["uav_h"]  # truth, not the noisy fix
        assert row["pad_x"] == b["truth"]["pad_x"] == pytest.approx(b["truth"]["usv_x"] + 1.0)
        assert row["d"] == pytest.approx(np.hypot(row["uav_x"] - row["pad_x"],
                                                  row["uav_y"] - row["pad_y"]))
        assert row["uav_est_err"] > 0


def test_cli_bench_landings_over_seeds(tmp_path):
    scenario = tmp_path / "short.yaml"
    scenario.write_text(f"extends: {ROOT / NOMINAL}\nhorizon: 20\nduration_s: 1.0\n"
                        "comms: {loss_probability: 0.5}\n")
    result = run_main("bench", "landings", "--config", scenario, "--algorithms", "distributed",
                      "--seeds", "2")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert lines[0].startswith("| scenario | algorithm | runs | landed %")
    cells = [c.strip() for c in lines[2].strip("|").split("|")]
    assert cells[:4] == ["short", "distributed", "2", "0"]  # 1 s is too short to land
    assert cells[4] == "2 no touchdown"
    bad = run_main("bench", "landings", "--config", scenario, "--seeds", "0")
    assert bad.returncode == 2 and "--seeds" in bad.stderr


def test_the_console_summary_shows_the_touchdown_outcome_and_closing_speed(capsys):
    """In waves the figures a user needs first: how the touchdown went and the closing speed
    to the pad (the UAV's own vertical speed alone says 0.014 m/s on a 0.43 m/s landing)."""
    import dataclasses

    from dmpc_codegen.cli.simulate import echo_summary
    summary = simulate(_short(NOMINAL, duration_s=0.5), "distributed").summary
    wavy = dataclasses.replace(summary, touched_down=True, touchdown_outcome="hard_landing",
                               touchdown_relative_speed_mps=0.4321,
                               touchdown_vertical_speed_mps=0.0141)
    echo_summary(wavy)
    lines = {line.split()[0]: line.split()[1] for line in capsys.readouterr().out.splitlines()}
    assert lines["touchdown_outcome"] == "hard_landing"
    assert lines["touchdown_relative_speed_mps"] == "0.432"
    assert lines["touchdown_vertical_speed_mps"] == "0.014"
