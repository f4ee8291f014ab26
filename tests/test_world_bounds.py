"""Worlds that `check` accepts stay finite: RK4 stability, physical seas, a substep cap; a
world that still diverges stops the run naming the world, in every kind of run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dmpc_codegen.campaign import runner
from dmpc_codegen.campaign.worker import run_one
from dmpc_codegen.config import config_from_dict, load_config
from dmpc_codegen.config.world import QuadrotorParams
from dmpc_codegen.plants import simulated_uav, simulated_usv
from dmpc_codegen.errors import ConfigError, WorldError
from dmpc_codegen.sim.simulator import simulate
from dmpc_codegen.world import vehicles
from dmpc_codegen.world.quadrotor import QuadrotorPlant, rk4_step, quadrotor_rhs
from dmpc_codegen.world.vehicles import UAVWorld

G = 9.81
SMALL = {"horizon": 20, "outer_horizon": 20, "inner_horizon": 10, "duration_s": 2.0}
QUAD = {"model": "quadrotor", "quadratic_drag": 0.0}


def world_error(world: dict, **top) -> str:
    with pytest.raises(ConfigError) as info:
        config_from_dict({"world": world, **top})
    return str(info.value)


@pytest.mark.parametrize("world", [
    {"uav": {"model": "quadrotor", "integration_step_s": 0.05,
             "linear_drag": [100.0, 100.0, 100.0]}},
    {"uav": {"model": "quadrotor", "integration_step_s": 0.05, "quadratic_drag": 10.0},
     "wind": {"mean_mps": [50.0, 50.0]}},
    {"uav": {"model": "quadrotor", "tau_roll_s": 0.001}},
    {"uav": {"model": "quadrotor", "motor_lag_s": 0.0005}},
])
def test_an_rk4_step_outside_its_stability_region_is_refused_naming_the_step(world):
    message = world_error(world)
    assert message.startswith("world.uav.integration_step_s: RK4 is unstable")
    assert "\n" not in message


def test_the_rk4_bound_is_the_real_axis_limit_with_margin():
    # Two RK4 steps per T_s = 0.05: a decaying mode −k is stable with margin while
    # 0.025·k ≤ 0.8·2.785 (|1 + z + z²/2 + z³/6 + z⁴/24| ≤ 1 at z = −2.785).
    limit = 0.8 * 2.785 / 0.025
    ok = {**QUAD, "integration_step_s": 0.025, "linear_drag": [limit * 0.999, 0.1, 0.1]}
    config_from_dict({"world": {"uav": ok}})
    bad = {**ok, "linear_drag": [limit * 1.001, 0.1, 0.1]}
    assert "x drag" in world_error({"uav": bad})


def test_quadratic_drag_counts_at_the_largest_airspeed():
    # V = ‖(√2·max_speed, max |w|)‖ + ‖mean wind‖ (no turbulence); the drag's Jacobian
    # c_q (‖v‖ I + v vᵀ/‖v‖) has largest eigenvalue 2 c_q V.
    airspeed = math.hypot(math.sqrt(2) * 5.0, 1.0) + math.hypot(30.0, 40.0)
    c_limit = (0.8 * 2.785 / 0.025 - 0.1) / (2 * airspeed)
    world = {"uav": {**QUAD, "integration_step_s": 0.025}, "wind": {"mean_mps": [30.0, 40.0]}}
    world["uav"]["quadratic_drag"] = c_limit * 0.999
    config_from_dict({"world": world})
    world["uav"]["quadratic_drag"] = c_limit * 1.001
    assert "V = 57.1 m/s" in world_error(world)


def _fly(params: QuadrotorParams, steps: int = 60) -> np.ndarray:
    plant = QuadrotorPlant(load_config(None), params, [0.0, 0.0, 5.0], [3.0, 0.0, 0.0])
    for _ in range(steps):
        plant.step(np.zeros(3))
    return plant.x


def test_the_bound_separates_a_finite_plant_from_a_diverging_one():
    accepted = QuadrotorParams(model="quadrotor", integration_step_s=0.025, quadratic_drag=0.0,
                               linear_drag=[88.0, 0.1, 0.1])
    refused = accepted.model_copy(update={"integration_step_s": 0.05,
                                          "linear_drag": (100.0, 0.1, 0.1)})
    assert np.isfinite(_fly(accepted)).all() and abs(_fly(accepted)[3]) < 1e-3
    assert not (np.abs(_fly(refused)) < 1e6).all()  # what the bound refuses does blow up


@pytest.mark.parametrize("step", [1e-300, 0.05 / 1001])
def test_an_integration_step_finer_than_the_substep_cap_is_refused(step):
    message = world_error({"uav": {"integration_step_s": step}})
    assert message == (f"world.uav.integration_step_s: must be at least sample_time/1000 = "
                       f"5e-05 s (RK4 steps per sample period), got {step:g}")
    with pytest.raises(ConfigError, match="world.uav.integration_step_s"):
        rk4_step(quadrotor_rhs(QuadrotorParams(), 0.4, 1.0), 0.05, step)


def test_a_peak_period_below_the_physical_range_is_refused_even_in_calm_water():
    assert world_error({"sea": {"peak_period_s": 1e-300}}) == (
        "world.sea.peak_period_s: must be at least 0.5, got 1e-300")


def test_a_sea_steeper_than_breaking_waves_is_refused_naming_the_wave_height():
    tp = 2.0
    limit = G * tp**2 / (2 * math.pi) / 7  # H_s ≤ λ_p/7, deep water λ_p = g T_p²/2π
    config_from_dict({"world": {"sea": {"significant_wave_height_m": limit * 0.999,
                                        "peak_period_s": tp}}})
    message = world_error({"sea": {"significant_wave_height_m": limit * 1.001,
                                   "peak_period_s": tp}})
    assert message.startswith("world.sea.significant_wave_height_m: must be at most λ_p/7 = "
                              f"{limit:.3g} m")
    assert "world.sea.peak_period_s 2 s" in message
    assert world_error({"sea": {"significant_wave_height_m": 0.5, "peak_period_s": 0.6}})


def test_the_shipped_scenarios_are_inside_the_bounds():
    for name in ("sea_state_2", "sea_state_3", "sea_state_4", "gusts", "everything"):
        load_config(f"configs/scenarios/{name}.yaml")


WAVES = {"sea": {"significant_wave_height_m": 1.9, "peak_period_s": 6.0}}


def test_the_uav_starts_at_rest_in_the_world_frame_over_a_heaving_deck():
    config = config_from_dict({"world": WAVES})
    init = config.initial
    uav = UAVWorld(config, config.world, init.x_h(), init.x_v())
    deck = uav.pad(0)
    assert abs(deck.pad_vertical_speed) > 0.05  # the deck does move at t = 0
    truth = uav.truth
    assert truth.vertical_speed == init.uav.velocity[2] == 0.0
    assert truth.altitude == pytest.approx(init.x_v()[0] + deck.pad_height)
    assert truth.x_v[1] == pytest.approx(-deck.pad_vertical_speed)  # ḣ = w − ż_pad
    np.testing.assert_array_equal(uav.estimate()[1], truth.x_v)


@pytest.fixture
def diverging_uav(monkeypatch):
    """The UAV's linear body turns NaN at its third step (what a diverged world does)."""
    original = vehicles._LinearUAV.step

    def step(self, command, wind):
        original(self, command, wind)
        self.steps_taken = getattr(self, "steps_taken", 0) + 1
        if self.steps_taken == 3:
            self.z_w = np.array([np.nan, np.nan])

    monkeypatch.setattr(vehicles._LinearUAV, "step", step)


MESSAGE = r"^world: the simulated UAV's true state is not finite at t = 0\.15 s \(step 3\)"


def test_a_non_finite_plant_stops_simulate_naming_the_world(diverging_uav):
    with pytest.raises(WorldError, match=MESSAGE):
        simulate(config_from_dict(SMALL), "distributed")


def test_a_non_finite_plant_stops_a_deployed_simulated_vehicle(diverging_uav, monkeypatch):
    vehicle = simulated_uav(config_from_dict(SMALL))
    with pytest.raises(WorldError, match=MESSAGE):
        for step in range(5):
            vehicle.apply(step, np.zeros(3))
    monkeypatch.setattr(vehicles.Sea, "deck_at", lambda self, t: vehicles.Sea.deck(self, np.nan))
    boat = simulated_usv(config_from_dict(SMALL))
    with pytest.raises(WorldError, match="^world: the simulated USV's true state is not finite"):
        boat.apply(1, np.zeros(2))


def test_a_non_finite_plant_is_recorded_by_a_campaign_worker_naming_the_world(
        tmp_path, diverging_uav):
    (tmp_path / "base.yaml").write_text("horizon: 20\nouter_horizon: 20\ninner_horizon: 10\n"
                                        "duration_s: 1.0\n")
    spec = tmp_path / "spec.yaml"
    spec.write_text("base: base.yaml\nalgorithms: [distributed]\nruns: 1\nseed: 7\nvary:\n"
                    "  comms.delay_steps: {choice: [0, 1]}\n")
    campaign = runner.prepare(spec, tmp_path / "out")
    record = run_one(campaign.base, campaign.tasks[0], "python")
    assert record.error.startswith("WorldError: world: the simulated UAV's true state")


def _description(schema: dict, model: str, field: str) -> str:
    return " ".join(schema["$defs"][model]["properties"][field]["description"].split())


@pytest.mark.parametrize("model, field, phrase", [
    ("SeaParams", "band", "Must satisfy 0 < low < high"),
    ("SensorParams", "rate_hz", "whole number of sample periods (``sample_time``), so at most "
                                "1/sample_time"),
    ("SensorParams", "latency_s", "at the first step at or after its arrival"),
    ("SeaParams", "significant_wave_height_m", "At most λ_p/7 = g T_p²/(14π)"),
    ("SeaParams", "peak_period_s", "H_s ≤ λ_p/7"),
    ("QuadrotorParams", "integration_step_s", "at most 1000 of them, and RK4 must be stable"),
])
def test_the_schema_states_the_world_rules_between_keys(model, field, phrase):
    """JSON Schema compares no two values of a config, so `schema` accepts what these rules
    refuse (band [3, 0.5], rate_hz 1000 at T_s 0.05): each key's description states its rule."""
    from dmpc_codegen.config.jsonschema import json_schema
    assert phrase in _description(json_schema(), model, field)


@pytest.mark.parametrize("world, key", [
    ({"sea": {"band": [3.0, 0.5]}}, "world.sea.band"),
    ({"sensors": {"rate_hz": 1000.0}}, "world.sensors.rate_hz"),
])
def test_what_the_schema_describes_check_refuses(world, key):
    assert world_error(world).startswith(f"{key}: ")


def test_a_non_finite_plant_stops_vehicle_sim_with_one_line_naming_the_world(
        tmp_path, diverging_uav):
    from click.testing import CliRunner

    from dmpc_codegen.cli import main

    from .helpers.net import free_port
    config = tmp_path / "short.yaml"
    config.write_text("duration_s: 1.0\n")
    result = CliRunner().invoke(main, ["vehicle-sim", "uav", "--mavlink",
                                       f"udpout:127.0.0.1:{free_port()}", "--config",
                                       str(config), "--duration", "1.0"])
    assert result.exit_code == 2, result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error")]
    assert len(errors) == 1 and "world: the simulated UAV's true state is not finite" in errors[0]
