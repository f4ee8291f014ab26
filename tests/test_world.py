"""The world's physics against formulas: quadrotor, sea, Dryden wind, Kalman filter, streams."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal
import scipy.stats

from dmpc_codegen.config import load_config
from dmpc_codegen.errors import ConfigError
from dmpc_codegen.models import GRAVITY, uav_horizontal, uav_vertical, usv
from dmpc_codegen.config import config_from_dict
from dmpc_codegen.config.world import (QuadrotorParams, SeaParams, TouchdownParams,
                                       WindParams)
from dmpc_codegen.world.quadrotor import QuadrotorPlant
from dmpc_codegen.world.sea import Sea, jonswap
from dmpc_codegen.world.sensors import (FixSensor, KalmanFilter, LatestFix,
                                        white_acceleration_noise)
from dmpc_codegen.world.streams import world_rng
from dmpc_codegen.world.touchdown import Touchdown, classify
from dmpc_codegen.world.wind import KNOT_MPS, Wind, dryden_scales, w20_mps

CONFIG = load_config(None)


def world_from_dict(data):
    return config_from_dict({"world": data}).world
IDEAL = QuadrotorParams(model="quadrotor", tau_roll_s=0.0, tau_pitch_s=0.0, motor_lag_s=0.0,
                        tilt_max_rad=None, thrust_max_mps2=None,
                        linear_drag=[*CONFIG.uav.drag, 0.0], quadratic_drag=0.0)


def _fly(params, commands):
    """Quadrotor and linear models side by side under the same commands."""
    quad = QuadrotorPlant(CONFIG, params, [0.0, 0.0, 7.0], [0.0, 0.0, 0.0])
    h, v = uav_horizontal(CONFIG), uav_vertical(CONFIG)
    x_h, x_v = np.zeros(4), np.array([7.0, 0.0])
    quads, lins = [], []
    for u in commands:
        quad.step(u)
        x_h, x_v = h.step(x_h, u[:2]), v.step(x_v, u[2:])
        quads.append(quad.x.copy())
        lins.append(np.r_[x_h, x_v])
    return np.array(quads), np.array(lins)


def _random_commands(rng, steps, a_max, hold=10):
    blocks = [np.r_[rng.uniform(-a_max, a_max, 2), rng.uniform(-1, 1)]
              for _ in range(steps // hold)]
    return np.repeat(blocks, hold, axis=0)


def test_ideal_quadrotor_vertical_is_the_linear_model():
    # With ideal loops the vertical thrust term is exactly (k_w w_cmd − w)/τ_w: only RK4 error.
    commands = _random_commands(np.random.default_rng(1), 200, 2.0)
    quad, lin = _fly(IDEAL, commands)
    assert np.abs(quad[:, 2] - lin[:, 4]).max() < 1e-6
    assert np.abs(quad[:, 5] - lin[:, 5]).max() < 1e-6


def test_ideal_quadrotor_pure_pitch_at_hover_is_the_linear_model():
    # a_y = 0 and w = w_cmd = 0: thrust·sin θ = g·tan θ = a_x exactly.
    commands = np.zeros((200, 3))
    commands[:, 0] = np.repeat(np.random.default_rng(2).uniform(-3, 3, 20), 10)
    quad, lin = _fly(IDEAL, commands)
    assert np.abs(quad[:, [0, 3]] - lin[:, [0, 2]]).max() < 1e-6
    assert np.abs(quad[:, [1, 4]]).max() == 0.0


def test_ideal_quadrotor_tracks_linear_model_within_mapping_bound():
    """Stated bound: the only mismatches of the ideal vehicle are the paper's map (a_y/cos θ)
    and the thrust changing inside a sample as w moves, |Δa| ≤ δ_k with
    δ_k = |a_y|(1/cos θ_k − 1)·T_max/T_0 + ‖a‖·ΔT_k/T_0 per step, so the position error is at most
    Σ_j Σ_{i ≤ j} δ_i T_s² (drag only shrinks it). Computed from the linear model alone."""
    commands = _random_commands(np.random.default_rng(3), 200, 2.0)
    quad, lin = _fly(IDEAL, commands)
    vert, ts = CONFIG.uav.vertical, CONFIG.sample_time
    w = np.r_[0.0, lin[:-1, 5]]
    excess = (vert.k_w * commands[:, 2] - w) / vert.tau_w
    t0 = GRAVITY + excess
    change = np.abs(excess) * (1 - np.exp(-ts / vert.tau_w))
    theta = np.arctan(np.abs(commands[:, 0]) / t0)
    delta = (np.abs(commands[:, 1]) * (1 / np.cos(theta) - 1) * (t0 + change) / t0
             + np.linalg.norm(commands[:, :2], axis=1) * change / t0)
    bound = np.cumsum(np.cumsum(delta)) * ts * ts
    error = np.linalg.norm(quad[:, :2] - lin[:, :2], axis=1)
    assert np.all(error <= bound + 1e-9)
    assert error.max() < 0.5  # and the bound itself is small: < 0.5 m after 10 s


def test_quadrotor_limits_tilt_and_lags_thrust():
    params = QuadrotorParams(model="quadrotor", tilt_max_rad=0.3, motor_lag_s=0.05)
    quad = QuadrotorPlant(CONFIG, params, [0.0, 0.0, 7.0], [0.0, 0.0, 0.0])
    quad.step(np.array([20.0, 0.0, 0.0]))
    assert quad.setpoint[1] == pytest.approx(0.3)
    quad = QuadrotorPlant(CONFIG, params, [0.0, 0.0, 7.0], [0.0, 0.0, 0.0])
    quad.step(np.array([0.0, 0.0, 1.0]))  # a step up in thrust reaches the rotors late
    demanded = GRAVITY + 1.0 / CONFIG.uav.vertical.tau_w
    assert GRAVITY < quad.x[8] < demanded - 0.5


def test_quadrotor_hovers_in_still_air_and_drifts_downwind():
    params = QuadrotorParams(model="quadrotor")
    quad = QuadrotorPlant(CONFIG, params, [0.0, 0.0, 7.0], [0.0, 0.0, 0.0])
    for _ in range(20):
        quad.step(np.zeros(3))
    assert np.abs(quad.x[:6] - [0, 0, 7, 0, 0, 0]).max() < 1e-12
    for _ in range(20):
        quad.step(np.zeros(3), np.array([3.0, -1.0, 0.0]))
    assert quad.x[3] > 0 and quad.x[4] < 0


def test_quadrotor_rejects_step_not_dividing_sample_time():
    with pytest.raises(ConfigError, match="world.uav.integration_step_s"):
        QuadrotorPlant(CONFIG, QuadrotorParams(integration_step_s=0.007), [0, 0, 1], [0, 0, 0])


@pytest.mark.parametrize("hs, tp", [(0.3, 2.3), (0.9, 4.0), (1.9, 6.0)])
def test_sea_significant_height_matches_hs(hs, tp):
    sea = Sea(SeaParams(significant_wave_height_m=hs, peak_period_s=tp), world_rng(4, "sea"))
    heave = sea.deck(np.arange(0.0, 3600.0, 0.1)).heave
    assert 4 * heave.std() == pytest.approx(hs, rel=0.05)


def test_sea_spectrum_peaks_at_peak_period_at_rest():
    tp = 4.0
    sea = Sea(SeaParams(significant_wave_height_m=0.9, peak_period_s=tp, components=200),
              world_rng(5, "sea"))
    fs = 4.0
    heave = sea.deck(np.arange(0.0, 4 * 3600.0, 1 / fs)).heave
    f, psd = scipy.signal.welch(heave, fs=fs, nperseg=4096)
    assert 1 / f[np.argmax(psd)] == pytest.approx(tp, rel=0.05)


def test_jonswap_integrates_to_hs():
    # m₀ = ∫S dω ≈ H_s²/16 (α_γ normalization is approximate to ~1 %).
    omega = np.linspace(0.05, 40, 200000)
    m0 = np.trapezoid(jonswap(omega, 2.0, 6.0, 3.3), omega)
    assert 4 * np.sqrt(m0) == pytest.approx(2.0, rel=0.02)


def test_encounter_frequency_of_moving_boat():
    params = SeaParams(significant_wave_height_m=0.9, peak_period_s=4.0, direction_deg=90.0)
    rest = Sea(params, world_rng(0, "sea"))
    moving = Sea(params, world_rng(0, "sea"), speed=2.0, heading=np.pi / 2)  # following sea
    expected = rest.omega - rest.omega**2 * 2.0 / GRAVITY
    np.testing.assert_allclose(moving.encounter, expected)
    assert np.any(moving.encounter < 0) or np.all(rest.omega < GRAVITY / 2.0)


def test_sea_pad_height_and_speed_at_lever_arm():
    params = SeaParams(significant_wave_height_m=0.9, peak_period_s=4.0, direction_deg=30.0,
                       pad_lever_arm_m=[1.0, 0.5, 0.3])
    sea = Sea(params, world_rng(6, "sea"))
    t = np.arange(0.0, 60.0, 0.01)
    deck = sea.deck(t)
    np.testing.assert_allclose(deck.pad_height,
                               deck.heave + 0.3 - 1.0 * deck.pitch + 0.5 * deck.roll)
    numeric = np.gradient(deck.pad_height, t)
    assert np.abs(numeric[1:-1] - deck.pad_vertical_speed[1:-1]).max() < 1e-3
    # slope band [0.5, 3]·ω_p: roll/pitch of a few degrees, not tens.
    assert 0.02 < np.hypot(deck.roll, deck.pitch).std() < 0.15


def test_calm_sea_is_flat():
    deck = Sea(SeaParams(), world_rng(0, "sea")).deck(np.arange(0.0, 10.0, 0.05))
    assert not deck.pad_height.any() and not deck.tilt.any()


def test_dryden_scales_follow_mil_f_8785c():
    sigma, length = dryden_scales(30 * 0.3048, 30 * KNOT_MPS)
    base = 0.177 + 0.000823 * 30
    assert sigma[2] == pytest.approx(0.1 * 30 * 1852 / 3600)
    assert sigma[0] == pytest.approx(sigma[2] / base**0.4)
    assert length[0] == pytest.approx(30 / base**1.2 * 0.3048)
    assert length[2] == pytest.approx(30 * 0.3048)
    assert dryden_scales(0.5, 1.0)[1][2] == pytest.approx(10 * 0.3048)  # clamped at 10 ft
    assert w20_mps(WindParams(mean_mps=[3.0, 4.0], turbulence="auto")) == pytest.approx(5.0)


def _autocorrelation(x, lag):
    x = x - x.mean()
    return np.mean(x[:-lag] * x[lag:]) / x.var()


def test_dryden_std_and_correlation_match_formulas():
    ts, speed, altitude = 0.05, 5.0, 1.0
    wind = Wind(WindParams(mean_mps=[speed, 0.0], turbulence="moderate"), world_rng(7, "wind"), ts)
    samples = np.array([wind.sample(altitude, np.zeros(3)) for _ in range(120000)])
    sigma, length = dryden_scales(altitude, 30 * KNOT_MPS)
    np.testing.assert_allclose((samples - wind.mean).std(axis=0), sigma, rtol=0.06)
    for lag in (4, 20, 60):
        xi = speed * ts * lag
        assert _autocorrelation(samples[:, 0], lag) == pytest.approx(
            np.exp(-xi / length[0]), abs=0.03)
        for ch in (1, 2):
            assert _autocorrelation(samples[:, ch], lag) == pytest.approx(
                (1 - xi / (2 * length[ch])) * np.exp(-xi / length[ch]), abs=0.03)


def test_dryden_std_does_not_depend_on_step():
    stds = []
    for ts in (0.01, 0.1):
        wind = Wind(WindParams(turbulence="light"), world_rng(8, "wind"), ts)
        stds.append(np.std([wind.sample(1.0, np.zeros(3))[2] for _ in range(60000)]))
    assert stds[0] == pytest.approx(stds[1], rel=0.06)


def test_no_turbulence_is_the_mean_wind():
    wind = Wind(WindParams(mean_mps=[2.0, 1.0]), world_rng(0, "wind"), 0.05)
    np.testing.assert_array_equal(wind.sample(3.0, np.zeros(3)), [2.0, 1.0, 0.0])


def _nees_run(rng, model, q, sigma, period, latency, steps):
    kf = KalmanFilter(model, q, sigma, np.zeros(model.nx), np.eye(model.nx) * 1e-2, latency)
    x = rng.multivariate_normal(np.zeros(model.nx), np.eye(model.nx) * 1e-2)
    sensor = FixSensor(sigma, period, latency, rng)
    nees = []
    chol = np.linalg.cholesky(q + 1e-15 * np.eye(model.nx))
    for k in range(steps):
        estimate = kf.estimate(k, sensor.observe(k, x))
        error = x - estimate
        nees.append(error @ np.linalg.solve(kf.P, error))
        u = rng.uniform(-1, 1, model.nu)
        kf.applied(k, u)
        x = model.A @ x + model.B @ u + chol @ rng.standard_normal(model.nx)
    return np.array(nees)


@pytest.mark.parametrize("period, latency", [(1, 0), (2, 2)])
def test_kalman_filter_is_consistent_on_its_own_model(period, latency):
    model = usv(CONFIG)
    q = white_acceleration_noise(model, [(0, 2), (1, 3)], 0.5)
    sigma = np.array([0.02, 0.02, 0.05, 0.05])
    rng = np.random.default_rng(9)
    runs = 50
    nees = np.array([_nees_run(rng, model, q, sigma, period, latency, 100) for _ in range(runs)])
    mean = nees.mean(axis=0)
    low, high = scipy.stats.chi2.ppf([0.025, 0.975], model.nx * runs) / runs
    inside = np.mean((mean >= low) & (mean <= high))
    assert inside >= 0.9


def test_latest_fix_holds_delayed_fixes():
    sensor = FixSensor(np.zeros(2), 2, 1, np.random.default_rng(0))
    est = LatestFix(np.zeros(2))
    seen = [est.estimate(k, sensor.observe(k, np.array([k, -k], float)))[0] for k in range(6)]
    assert seen == [0, 0, 0, 2, 2, 4]  # fix of step 2 arrives at 3, of step 4 at 5


def test_streams_are_named_separate_and_leave_links_alone():
    draws = {name: world_rng(3, name).uniform() for name in ("sea", "wind", "sensors.uav")}
    assert len(set(draws.values())) == 3
    assert world_rng(3, "sea").uniform() == draws["sea"]
    links = [g.uniform() for g in np.random.default_rng(3).spawn(2)]
    assert draws["sea"] not in links and draws["wind"] not in links
    with pytest.raises(ValueError, match="unknown world stream"):
        world_rng(3, "waves")


def test_sea_is_deterministic_by_seed():
    params = SeaParams(significant_wave_height_m=1.0, peak_period_s=4.5)
    t = np.linspace(0, 30, 301)
    a = Sea(params, world_rng(11, "sea")).deck(t).pad_height
    b = Sea(params, world_rng(11, "sea")).deck(t).pad_height
    c = Sea(params, world_rng(12, "sea")).deck(t).pad_height
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


@pytest.mark.parametrize("touchdown, outcome", [
    (Touchdown(0.3, 0.2, 3.0, 0.1), "landed"),
    (Touchdown(1.2, 0.2, 3.0, 0.1), "off_pad"),
    (Touchdown(0.3, 0.9, 3.0, 0.1), "hard_landing"),
    (Touchdown(0.3, 0.2, 12.0, 0.1), "tilted_deck"),
])
def test_touchdown_classification(touchdown, outcome):
    assert classify(touchdown, 1.0, TouchdownParams()) == outcome


@pytest.mark.parametrize("data, message", [
    ({"sea": {"band": [3.0, 1.0]}}, "world.sea.band: must satisfy 0 < low < high"),
    ({"wind": {"turbulence": "gale"}}, "world.wind.turbulence: must be one of none, auto"),
    ({"sensors": {"extra": 1}}, "world.sensors.extra: unknown key"),
    ({"uav": {"tau_roll_s": -1.0}}, "world.uav.tau_roll_s: must be non-negative, got -1.0"),
])
def test_world_params_errors_name_the_key(data, message):
    with pytest.raises(ConfigError, match=message.replace(".", r"\.")):
        world_from_dict(data)


def test_default_world_is_the_controllers_model_bit_for_bit():
    from dmpc_codegen.config.world import WorldParams
    from dmpc_codegen.world.vehicles import UAVWorld, USVWorld
    init = CONFIG.initial
    uav = UAVWorld(CONFIG, WorldParams(), init.x_h(), init.x_v())
    boat = USVWorld(CONFIG, WorldParams(), init.x_b())
    h, v, b = uav_horizontal(CONFIG), uav_vertical(CONFIG), usv(CONFIG)
    x_h, x_v, x_b = init.x_h(), init.x_v(), init.x_b()
    rng = np.random.default_rng(0)
    for _ in range(50):
        command, boat_command = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 2)
        uav.step(command)
        boat.step(boat_command)
        x_h, x_v = h.step(x_h, command[:2]), v.step(x_v, command[2:])
        x_b = b.step(x_b, boat_command)
        for got, want in ((uav.truth.x_h, x_h), (uav.truth.x_v, x_v), (uav.estimate()[0], x_h),
                          (uav.estimate()[1], x_v), (boat.truth.x_b, x_b), (boat.estimate(), x_b)):
            np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(boat.truth.pad_xy, x_b[:2])


WAVY = {"sea": {"significant_wave_height_m": 0.9, "peak_period_s": 4.0,
                "pad_lever_arm_m": [0.5, 0.3, 0.2]},
        "wind": {"mean_mps": [4.0, 0.0], "turbulence": "auto"}}


def test_uav_height_is_above_the_moving_pad():
    from dmpc_codegen.world.vehicles import UAVWorld, USVWorld
    world = world_from_dict(WAVY)
    init = CONFIG.initial
    uav = UAVWorld(CONFIG, world, init.x_h(), init.x_v())
    boat = USVWorld(CONFIG, world, init.x_b())
    assert uav.truth.x_v[0] == pytest.approx(init.x_v()[0])  # the config's height is above the pad
    for _ in range(40):
        uav.step(np.zeros(3))
        boat.step(np.zeros(2))
        deck = boat.truth.deck
        assert uav.truth.x_v[0] == pytest.approx(uav.truth.altitude - deck.pad_height)
        assert uav.truth.x_v[1] == pytest.approx(uav.truth.vertical_speed
                                                 - deck.pad_vertical_speed)


def test_changing_the_wind_leaves_the_sea_alone():
    from dmpc_codegen.world.vehicles import USVWorld
    calm_air = world_from_dict({"sea": WAVY["sea"]})
    a, b = (USVWorld(CONFIG, w, CONFIG.initial.x_b()) for w in (calm_air, world_from_dict(WAVY)))
    np.testing.assert_array_equal(a.sea.deck(np.arange(0, 20, 0.05)).pad_height,
                                  b.sea.deck(np.arange(0, 20, 0.05)).pad_height)


def test_kalman_filter_bridges_fix_latency_on_a_moving_uav():
    """A 10 Hz fix 0.1 s late lags a UAV blown at ~4 m/s by ~0.5 m; the filter, predicting
    with the commands, stays near the fix noise (reported value, asserted loosely)."""
    from dmpc_codegen.world.vehicles import UAVWorld
    errors = {}
    for estimator in ("none", "kalman"):
        world = world_from_dict({**WAVY, "sensors": {
            "position_sigma_m": [0.02, 0.03], "velocity_sigma_mps": 0.05, "rate_hz": 10.0,
            "latency_s": 0.1, "estimator": estimator}})
        uav = UAVWorld(CONFIG, world, CONFIG.initial.x_h(), CONFIG.initial.x_v())
        err = []
        for _ in range(200):
            uav.step(np.zeros(3))
            err.append(uav.estimate()[0][:2] - uav.truth.x_h[:2])
        errors[estimator] = np.sqrt(np.mean(np.square(err)))
    assert errors["kalman"] < 0.05 < errors["none"]


@pytest.mark.parametrize("latency", [0.0, 0.049, 0.05, 0.06, 0.07, 0.1, 0.101, 0.35])
def test_a_fix_arrives_at_the_first_step_at_or_after_its_arrival_time(latency):
    from dmpc_codegen.world.estimation import StateEstimate
    config = config_from_dict({"world": {"sensors": {"latency_s": latency}}})
    ts = config.sample_time
    late = next(k for k in range(100) if k * ts >= latency - 1e-9)  # first step at or after
    sensor = StateEstimate(uav_horizontal(config), config.world.sensors, np.zeros(4),
                           world_rng(0, "sensors.uav"))
    for step in range(12):
        value = sensor.observe(step, np.full(4, float(step)))  # truth = the step's number
        assert value[0] == max(step - late, 0)
        sensor.applied(step, np.zeros(2))


def test_kalman_filter_corrects_a_fractional_latency_fix_at_the_instant_it_was_taken():
    """Noise-free fixes 0.06 s late (delivered 2 steps on): re-propagated from the instant each
    was taken, the estimate is the truth; the latest fix alone lags it."""
    from dmpc_codegen.world.vehicles import UAVWorld
    errors = {}
    for estimator in ("none", "kalman"):
        world = world_from_dict({"sensors": {"latency_s": 0.06, "estimator": estimator}})
        uav = UAVWorld(CONFIG, world, CONFIG.initial.x_h(), CONFIG.initial.x_v())
        rng, err = np.random.default_rng(3), []
        for _ in range(60):
            uav.step(np.r_[rng.uniform(-2, 2, 2), rng.uniform(-1, 1)])
            err.append(np.abs(uav.estimate()[0] - uav.truth.x_h).max())
        errors[estimator] = max(err[5:])
    assert errors["kalman"] < 1e-6 < 0.01 < errors["none"]
