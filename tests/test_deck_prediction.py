"""The USV's deck sensor and deck-motion predictor against formulas and independent computations."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from dmpc_codegen.config import config_from_dict, load_config
from dmpc_codegen.errors import ConfigError
from dmpc_codegen.estimation import DeckForecast, DeckPredictor, held_forecast
from dmpc_codegen.estimation.deck import expected_tilt_deg, tilt_deg
from dmpc_codegen.estimation.oscillators import OscillatorBank, steady_state_prior
from dmpc_codegen.estimation.spectrum import Lines, identify_lines, periodogram
from dmpc_codegen.world.deck_sensor import DeckSensor, run_deck_sensor
from dmpc_codegen.world.sea import DeckState, Sea
from dmpc_codegen.world.streams import world_rng

DT = 0.05
SMALL = {"oscillators": 12, "window_s": 30.0, "warmup_s": 15.0, "reidentify_every_s": 3.0}
METHODS = ("regression", "oscillators")


def _config(predictor=None, deck=None, sea=None):
    return config_from_dict({"landing": {"deck_predictor": predictor or {}},
                             "world": {"sea": sea or {}, "sensors": {"deck": deck or {}}}})


class MultiSine:
    """A deck that is a known sum of sinusoids: pad height, roll and pitch."""

    def __init__(self, omega, amplitude, phase, mean=0.7):
        self.omega, self.amplitude = np.asarray(omega), np.asarray(amplitude)
        self.phase, self.mean = np.asarray(phase), mean

    def deck(self, t) -> DeckState:
        arg = np.multiply.outer(np.asarray(t, float), self.omega) + self.phase
        height = self.mean + np.cos(arg) @ self.amplitude
        speed = -np.sin(arg) @ (self.amplitude * self.omega)
        roll = 0.1 * np.cos(arg + 0.5) @ self.amplitude
        pitch = 0.05 * np.sin(arg) @ self.amplitude
        return DeckState(height - self.mean, roll, pitch, height, speed)


class SwitchedSea:
    """One sea before ``t0``, another (another seed) from ``t0`` on."""

    def __init__(self, before: Sea, after: Sea, t0: float):
        self.before, self.after, self.t0 = before, after, t0

    def deck(self, t) -> DeckState:
        t = np.asarray(t, dtype=float)
        a, b = self.before.deck(t), self.after.deck(t)
        pick = t < self.t0
        return DeckState(*(np.where(pick, getattr(a, f), getattr(b, f))
                           for f in ("heave", "roll", "pitch", "pad_height",
                                     "pad_vertical_speed")))


def _forecasts(config, source, rng, seconds, horizon=40):
    sensor = DeckSensor(config.world.sensors.deck, source, rng)
    predictor = DeckPredictor(config.landing.deck_predictor, config.world.sensors.deck)
    out = []
    for step in range(int(round(seconds / DT))):
        predictor.update(sensor.read(step * DT))
        out.append(predictor.forecast(step, step * DT, horizon, DT))
    return out, predictor


SEA4 = {"significant_wave_height_m": 1.9, "peak_period_s": 6.0, "direction_deg": 45.0}


@pytest.mark.parametrize("method", METHODS)
def test_predictions_before_a_sea_change_equal_those_of_the_unchanged_world(method):
    config = _config({**SMALL, "method": method}, sea=SEA4)
    sea = Sea(config.world.sea, world_rng(3, "sea"), 1.0, 0.0)
    other = Sea(config.world.sea, world_rng(4, "sea"), 1.0, 0.0)
    t0 = 25.0
    plain, _ = _forecasts(config, sea, world_rng(3, "sensors.deck"), 30.0)
    changed, _ = _forecasts(config, SwitchedSea(sea, other, t0), world_rng(3, "sensors.deck"),
                            30.0)
    before = int(round(t0 / DT))
    assert plain[before - 1].converged  # identified (twice) before the change
    for a, b in zip(plain[:before], changed[:before]):
        if a is None:
            assert b is None
            continue
        for name in ("height", "vertical_speed", "tilt_deg", "sigma_height"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
    # The change is visible once its first sample arrived (latency 0.06 s): the test can fail.
    assert not np.array_equal(plain[before + 2].height, changed[before + 2].height)


def test_lines_of_a_known_multisine_sit_at_its_frequencies_with_its_power():
    tones, amplitude = np.array([0.8, 1.3, 2.1]), np.array([0.5, 0.3, 0.15])
    rng = np.random.default_rng(1)
    t = np.arange(3000) / 50.0
    x = np.cos(np.outer(t, tones) + [0.3, 1.0, 2.0]) @ amplitude
    x += 0.02 * rng.standard_normal(t.size)
    lines = identify_lines(x, 50.0, 32, 0.02**2)
    for tone, a in zip(tones, amplitude):
        near = np.abs(lines.omega - tone) < 0.2  # the Hann main lobe is ±2·2π/60 s
        centroid = np.sum(lines.power[near] * lines.omega[near]) / np.sum(lines.power[near])
        assert centroid == pytest.approx(tone, abs=0.01)
        # A Hann lobe keeps > 99 % of a tone's power within ±2 resolutions.
        assert np.sum(lines.power[near]) == pytest.approx(a**2 / 2, rel=0.05)
    assert np.sum(lines.power) == pytest.approx(np.sum(amplitude**2) / 2, rel=0.05)


def test_prediction_of_a_known_multisine_is_within_its_band_and_the_derived_bounds():
    config = _config({"method": "oscillators"})  # 60 s window, 32 lines
    tones, amplitude = np.array([0.8, 1.3, 2.1]), np.array([0.5, 0.3, 0.15])
    source = MultiSine(tones, amplitude, [0.3, 1.0, 2.0])
    forecasts, predictor = _forecasts(config, source, np.random.default_rng(7), 100.0, 60)
    noise = config.world.sensors.deck
    errors, bands = [], []
    for step in range(int(70 / DT), len(forecasts), 10):
        f = forecasts[step]
        truth = source.deck(step * DT + DT * np.arange(61))
        errors.append([f.height - truth.pad_height, f.vertical_speed - truth.pad_vertical_speed])
        bands.append([f.sigma_height, f.sigma_vertical_speed])
    rms, band = np.sqrt(np.mean(np.square(errors), axis=0)), np.mean(bands, axis=0)
    # Now (lead = the latency): filtering averages the noise, below one sample's σ.
    assert rms[0, 0] < noise.heave_sigma_m and rms[1, 0] < noise.vertical_speed_sigma_mps
    # τ = 2 s: the comb's lines sit within a tone's Hann lobe, ±2 resolutions Δω = 2π/60 s of
    # it, so the phase drifts by at most 2Δω·τ: error ≤ σ_signal · 2Δω·τ (height and rate).
    drift = 2 * (2 * np.pi / config.landing.deck_predictor.window_s) * 2.0
    sigma_height = np.sqrt(np.sum(amplitude**2) / 2)
    sigma_speed = np.sqrt(np.sum((amplitude * tones) ** 2) / 2)
    assert rms[0, 40] < sigma_height * drift and rms[1, 40] < sigma_speed * drift
    assert (rms <= 1.5 * band).all()  # the 1-σ band is not overconfident
    assert predictor.converged


TONES, AMPLITUDES, PHASES = np.array([0.8, 1.3, 2.1]), np.array([0.5, 0.3, 0.15]), [0.3, 1.0, 2.0]
QUIET = {"heave_sigma_m": 0.0, "vertical_speed_sigma_mps": 0.0, "attitude_sigma_deg": 0.0}


def _errors_and_bands(config, source, seconds, after_s, horizon=60, rng=None):
    forecasts, predictor = _forecasts(config, source, rng or np.random.default_rng(7), seconds,
                                      horizon)
    errors, bands = [], []
    for step in range(int(after_s / DT), len(forecasts), 10):
        f = forecasts[step]
        truth = source.deck(step * DT + DT * np.arange(horizon + 1))
        errors.append([f.height - truth.pad_height, f.vertical_speed - truth.pad_vertical_speed])
        bands.append([f.sigma_height, f.sigma_vertical_speed])
    return (np.sqrt(np.mean(np.square(errors), axis=0)), np.mean(bands, axis=0), predictor)


def test_regression_predicts_a_noise_free_multisine_up_to_the_block_means_attenuation():
    # A sum of M tones obeys an exact linear recurrence of order 2M, which the lagged
    # regressor contains: without noise the only error left is that the fit predicts block
    # means, a boxcar of Δ = 0.2 s that scales a tone by sinc(ωΔ/2).
    config = _config({"ridge": 1e-9, "warmup_ridge": 1e-9}, deck=QUIET)
    source = MultiSine(TONES, AMPLITUDES, PHASES)
    rms, _, predictor = _errors_and_bands(config, source, 70.0, 50.0, 100)
    step = predictor.core.step
    loss = 1 - np.sinc(TONES * step / 2 / np.pi)
    assert rms[0].max() < 1.2 * np.sum(AMPLITUDES * loss) + 1e-4
    assert rms[1].max() < 1.2 * np.sum(AMPLITUDES * TONES * loss) + 1e-3


def test_regression_recovers_the_frequencies_of_a_noisy_multisine_and_bounds_its_error():
    config = _config()  # the default predictor: regression
    source = MultiSine(TONES, AMPLITUDES, PHASES)
    rms, band, predictor = _errors_and_bands(config, source, 100.0, 70.0)
    model = predictor.core.models[0][0]  # the warm-up model: height and rate, 4 s of lags
    poles = model.poles()
    frequency = np.abs(np.angle(poles)) / predictor.core.step
    for tone in TONES:
        near = np.abs(frequency - tone) < 0.01
        assert near.any() and np.abs(poles[near]).max() > 0.99, tone
    noise = config.world.sensors.deck
    # A deterministic signal: the error 2 s ahead is the sensor noise the fit leaves, below
    # one sample's σ (the oscillators' bound is σ_signal·2Δω·τ, ~10× larger).
    assert rms[0, 40] < noise.heave_sigma_m and rms[1, 40] < noise.vertical_speed_sigma_mps
    assert (rms <= 1.5 * band).all()  # the 1-σ band is not overconfident


def test_expected_tilt_is_the_mean_tilt_of_gaussian_roll_and_pitch():
    rng = np.random.default_rng(0)
    sigma = np.deg2rad(2.0)
    for mean_roll in np.deg2rad([0.0, 1.0, 3.0, 8.0]):
        roll = rng.normal(mean_roll, sigma, 200_000)
        pitch = rng.normal(0.0, sigma, 200_000)
        monte_carlo = np.mean(tilt_deg(roll, pitch))
        ours = expected_tilt_deg(mean_roll, 0.0, 2 * sigma**2)
        # Exact at a level mean (Rayleigh) and for a small band; ≤ 5 % between.
        assert ours == pytest.approx(monte_carlo, rel=0.05)
    assert expected_tilt_deg(0.0, 0.0, 2 * sigma**2) == pytest.approx(
        np.rad2deg(sigma) * np.sqrt(np.pi / 2), rel=1e-12)


@pytest.mark.parametrize("method", METHODS)
def test_forecast_warms_up_holding_the_latest_sample(method):
    config = _config({**SMALL, "method": method})
    source = MultiSine([1.0], [0.4], [0.0])
    # regression: the 4 s model has 1.5 pairs per unknown (41) at 16.3 s; a round of refits
    # takes reidentify_every_s (3 s).
    forecasts, predictor = _forecasts(config, source, np.random.default_rng(0), 19.5, 10)
    assert forecasts[0] is None  # nothing has arrived at t = 0 (latency 0.06 s)
    early = forecasts[int(10 / DT)]
    assert not early.converged and early.valid_from_step == int(10 / DT)
    sample = predictor.latest
    assert forecasts[-1].converged  # identified
    held = held_forecast(sample, 3, 10, DT)
    assert np.all(held.height == sample.pad_height) and held.horizon == 10


def test_deck_samples_do_not_depend_on_when_they_are_read():
    config = _config(sea=SEA4)
    sea = Sea(config.world.sea, world_rng(1, "sea"))
    params = config.world.sensors.deck
    stepwise = DeckSensor(params, sea, world_rng(1, "sensors.deck"))
    at_once = DeckSensor(params, sea, world_rng(1, "sensors.deck"))
    read = [m for k in range(200) for m in stepwise.read(k * DT)]
    assert read == at_once.read(199 * DT)
    assert len(read) == int((199 * DT - params.latency_s) * params.rate_hz) + 1


def test_a_sample_arrives_at_the_first_step_at_or_after_its_latency():
    config = _config(deck={"latency_s": 0.06, "rate_hz": 50.0})
    sensor = DeckSensor(config.world.sensors.deck, MultiSine([1.0], [0.3], [0.0]),
                        np.random.default_rng(0))
    assert sensor.read(0.05) == []  # taken at 0, due at 0.06
    got = sensor.read(0.10)  # samples taken at 0, 0.02, 0.04 (due ≤ 0.10)
    assert [round(m.time, 9) for m in got] == [0.0, 0.02, 0.04]


def test_deck_sensor_noise_has_the_configured_sigmas_and_none_is_the_truth():
    deck = {"heave_sigma_m": 0.03, "vertical_speed_sigma_mps": 0.07, "attitude_sigma_deg": 0.3}
    config = _config(deck=deck, sea=SEA4)
    sea = Sea(config.world.sea, world_rng(2, "sea"))
    samples = DeckSensor(config.world.sensors.deck, sea, world_rng(2, "sensors.deck")).read(200.)
    times = np.array([m.time for m in samples])
    truth = sea.deck(times)
    error = np.array([m.values() for m in samples]) - np.column_stack(
        [truth.pad_height, truth.pad_vertical_speed, truth.roll, truth.pitch])
    expected = [0.03, 0.07, np.deg2rad(0.3), np.deg2rad(0.3)]
    assert np.std(error, axis=0) == pytest.approx(expected, rel=0.05)
    quiet = _config(deck={"heave_sigma_m": 0.0, "vertical_speed_sigma_mps": 0.0,
                          "attitude_sigma_deg": 0.0}, sea=SEA4)
    exact = DeckSensor(quiet.world.sensors.deck, sea, world_rng(2, "sensors.deck")).read(1.0)
    assert [m.pad_height for m in exact] == [float(sea.deck(m.time).pad_height) for m in exact]


def test_run_deck_sensor_samples_the_runs_sea_from_its_own_stream():
    config = load_config("configs/scenarios/sea_state_3.yaml")
    sensor = run_deck_sensor(config, config.world)
    assert sensor.rng.bit_generator.state == world_rng(config.seed, "sensors.deck"
                                                       ).bit_generator.state
    assert not np.array_equal(world_rng(0, "sensors.deck").standard_normal(4),
                              world_rng(0, "sensors.usv").standard_normal(4))


def test_doubling_gives_the_riccati_solution_of_scipy():
    bank = OscillatorBank(6, 2, 0.02, [0.02, 0.05], 0.005)
    omega = np.linspace(0.6, 2.0, 6)
    bank.configure(Lines(omega, 0.05 * np.exp(-(omega - 1) ** 2), np.full(6, 0.02)), 0.0)
    f, q = bank._transition(0.02)
    ours = steady_state_prior(f, bank.H, q, bank.R)
    theirs = scipy.linalg.solve_discrete_are(f.T, bank.H.T, q, bank.R)
    assert np.allclose(ours, theirs, rtol=1e-8, atol=1e-12)


def test_periodogram_integrates_to_the_variance():
    x = np.random.default_rng(0).standard_normal(4096) * 0.3
    omega, psd = periodogram(x, 50.0)
    assert np.sum(psd) * (omega[1] - omega[0]) == pytest.approx(np.var(x), rel=0.05)


def test_deck_forecast_refuses_ragged_or_negative_bands():
    ok = dict(height=np.zeros(3), vertical_speed=np.zeros(3), tilt_deg=np.zeros(3),
              sigma_height=np.zeros(3), sigma_vertical_speed=np.zeros(3),
              sigma_tilt_deg=np.zeros(3), dt=0.05, converged=True, valid_from_step=0)
    assert DeckForecast(**ok).horizon == 2
    with pytest.raises(ValueError, match="1-D of one length"):
        DeckForecast(**{**ok, "tilt_deg": np.zeros(4)})
    with pytest.raises(ValueError, match="sigma_height: must be finite and non-negative"):
        DeckForecast(**{**ok, "sigma_height": -np.ones(3)})
    with pytest.raises(ValueError, match="height: must be finite"):
        DeckForecast(**{**ok, "height": np.array([0, np.nan, 0])})


def test_predictor_refuses_samples_out_of_order():
    config = _config(SMALL)
    samples = DeckSensor(config.world.sensors.deck, MultiSine([1.0], [0.3], [0.0]),
                         np.random.default_rng(0)).read(1.0)
    predictor = DeckPredictor(config.landing.deck_predictor, config.world.sensors.deck)
    predictor.update(samples)
    with pytest.raises(ValueError, match="not newer than the last one"):
        predictor.update(samples[-1:])


def test_landing_deck_defaults_to_fixed_and_bad_keys_name_themselves():
    config = load_config(None)
    assert config.landing.deck == "fixed"
    assert config.world.sensors.deck.rate_hz == 50.0
    with pytest.raises(ConfigError, match="landing.deck"):
        config_from_dict({"landing": {"deck": "moving"}})
    with pytest.raises(ConfigError, match=r"landing.deck_predictor.warmup_s: must be at most "
                                          r"landing.deck_predictor.window_s \(30\), got 40"):
        config_from_dict({"landing": {"deck_predictor": {"window_s": 30.0, "warmup_s": 40.0}}})
    with pytest.raises(ConfigError, match="world.sensors.deck.latency_s"):
        config_from_dict({"world": {"sensors": {"deck": {"latency_s": -0.1}}}})


def test_bench_naive_error_of_a_tone_is_the_formula():
    from dmpc_codegen.bench.deck_prediction import LEADS_S, squared_errors

    config = _config(SMALL, deck={"rate_hz": 20.0, "latency_s": 0.0, "heave_sigma_m": 0.0,
                                  "vertical_speed_sigma_mps": 0.0, "attitude_sigma_deg": 0.0})
    source = MultiSine([1.0], [0.4], [0.0])
    sensor = DeckSensor(config.world.sensors.deck, source, np.random.default_rng(0))
    _, naive, count = squared_errors(config, sensor, source, 130.0, 30.0, 0.5, methods=())
    lead = np.asarray(LEADS_S)
    # Holding a tone A cos(ωt + φ) for τ: E[(x(t+τ) − x(t))²] = A² (1 − cos ωτ).
    assert np.sqrt(naive[0] / count) == pytest.approx(0.4 * np.sqrt(1 - np.cos(lead)), rel=0.03)
    assert np.sqrt(naive[1] / count) == pytest.approx(0.4 * np.sqrt(1 - np.cos(lead)), rel=0.03)


def test_cli_bench_deck_prediction_prints_the_table_and_the_targets():
    from click.testing import CliRunner

    from dmpc_codegen.cli import main

    result = CliRunner().invoke(main, ["bench", "deck-prediction", "--sea-states", "3",
                                       "--seeds", "1", "--duration", "50", "--start", "30",
                                       "--cost-seconds", "3"])
    assert result.exit_code == 0, result.output
    rows = [line for line in result.output.splitlines() if line.startswith("| 3 |")]
    assert [row.split("|")[4].strip() for row in rows] == [
        "height (m)", "vertical_speed (m/s)", "tilt_deg (deg)"]
    # Each cell: regression / oscillators / naive (oracle).
    assert all(len(cell.split("(")[0].split(" / ")) == 3 for cell in rows[0].split("|")[5:-1])
    assert "calibration, sea state 3: RMS error / RMS 1-σ band" in result.output
    leads = [h.strip().removesuffix(" ahead") for h in next(
        line for line in result.output.splitlines()
        if line.startswith("| sea state |")).split("|")[5:-1]]
    for i, method in enumerate(("regression", "oscillators")):
        # The verdict is the table's: every cell where the method is not below naive, named
        # (the line starts the same whether it says yes or no).
        worse = [f"SS3 {row.split('|')[4].strip().split(' (')[0]} {lead}"
                 for row in rows for lead, cell in zip(leads, row.split("|")[5:-1])
                 if float(cell.split("(")[0].split(" / ")[i]) >= float(
                     cell.split("(")[0].split(" / ")[2])]
        verdict = "yes" if not worse else "no — " + ", ".join(worse)
        assert f"{method}: better than naive at every horizon: {verdict}\n" in result.output
        ratios = [line for line in result.output.splitlines()
                  if line.startswith(f"| {method} | vertical_speed |")]
        # RMS error / RMS band: a calibrated band (measured 0.75–1.14), not any positive number.
        assert len(ratios) == 1 and all(0.4 < float(r) < 2.5 for r in ratios[0].split("|")[3:-1])
        cost = [line for line in result.output.splitlines() if line.startswith(f"| {method} |")
                and line.split("|")[2].strip().isdigit()]
        assert len(cost) == 1 and cost[0].split("|")[2].strip() == "61"  # 3 s of steps
    bad = CliRunner().invoke(main, ["bench", "deck-prediction", "--sea-states", "7"])
    assert bad.exit_code == 2 and "--sea-states: unknown sea state '7'" in bad.output
    bad = CliRunner().invoke(main, ["bench", "deck-prediction", "--methods", "kalman"])
    assert bad.exit_code == 2 and "--methods: unknown method 'kalman'" in bad.output


def _count_calls(monkeypatch, cls, name):
    calls = []
    original = getattr(cls, name)

    def counted(self, *args, **kwargs):
        calls.append(1)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(cls, name, counted)
    return calls


def test_an_oscillator_identification_is_sliced_over_the_samples(monkeypatch):
    from dmpc_codegen.estimation.deck import REPLAY_PER_SLICE
    from dmpc_codegen.estimation.oscillators import BankStack

    config = _config({**SMALL, "method": "oscillators"})
    samples = DeckSensor(config.world.sensors.deck, MultiSine(TONES, AMPLITUDES, PHASES),
                         np.random.default_rng(0)).read(24.0)
    predictor = DeckPredictor(config.landing.deck_predictor, config.world.sensors.deck)
    updates = _count_calls(monkeypatch, BankStack, "update")
    per_sample, pending = [], []
    for sample in samples:
        before = len(updates)
        predictor.update([sample])
        per_sample.append(len(updates) - before)
        pending.append(predictor.core._pending is not None)
    # One slice per sample: the live filter's update and at most one chunk of the replay
    # (the old code replayed the whole 15 s window, 750 updates, inside one sample).
    assert max(per_sample) <= REPLAY_PER_SLICE + 1
    first = pending.index(True)
    assert sum(pending[first:first + 200]) > 10  # it took many samples
    assert predictor.converged and not predictor.core._pending
    # Once swapped in, the sliced banks are those of the whole identification done at once
    # (the same window, then the same samples): the forecasts agree bit for bit.
    unsliced = DeckPredictor(config.landing.deck_predictor.model_copy(update={"sliced": False}),
                             config.world.sensors.deck)
    unsliced.update(samples)
    assert not pending[-1] and sum(pending[-100:])  # an identification swapped in lately
    ours, theirs = (p.forecast(0, samples[-1].time, 40, DT) for p in (predictor, unsliced))
    assert np.array_equal(ours.height, theirs.height)
    assert np.array_equal(ours.sigma_tilt_deg, theirs.sigma_tilt_deg)


def test_regression_refits_are_sliced_and_a_round_takes_the_refit_period(monkeypatch):
    from dmpc_codegen.estimation.regression import LaggedRegression

    config = _config({**SMALL, "reidentify_every_s": 2.0})
    samples = DeckSensor(config.world.sensors.deck, MultiSine(TONES, AMPLITUDES, PHASES),
                         np.random.default_rng(0)).read(30.0)
    predictor = DeckPredictor(config.landing.deck_predictor, config.world.sensors.deck)
    fits = _count_calls(monkeypatch, LaggedRegression, "fit")
    per_sample = []
    for sample in samples:
        before = len(fits)
        predictor.update([sample])
        per_sample.append(len(fits) - before)
    core = predictor.core
    jobs = len(core._jobs)  # 2 pairs × 2 models × (leads + 1)
    blocks = round(2.0 / core.step)
    assert jobs == 4 * (core.models[0][0].leads + 1)
    assert max(per_sample) == int(np.ceil(jobs / blocks))  # a few solves per block, at most
    # Every fit is refreshed within one refit period of blocks.
    after = per_sample[int(20.0 * 50):]
    assert sum(after[:blocks * core.block]) >= jobs


def test_a_missed_sample_restarts_the_regressions_lags():
    config = _config(SMALL)
    samples = DeckSensor(config.world.sensors.deck, MultiSine(TONES, AMPLITUDES, PHASES),
                         np.random.default_rng(0)).read(40.0)
    predictor = DeckPredictor(config.landing.deck_predictor, config.world.sensors.deck)
    cut = int(30.0 * 50)
    predictor.update(samples[:cut])
    assert predictor.converged
    predictor.update(samples[cut + 1:cut + 2])  # one sample lost
    forecast = predictor.forecast(0, samples[cut + 1].time, 5, DT)
    assert not predictor.converged and not forecast.converged  # held, not a shifted regressor
    lags = predictor.core.raw.shape[0]  # p·M contiguous samples again
    predictor.update(samples[cut + 2:cut + 1 + lags - 1])
    assert not predictor.converged
    predictor.update(samples[cut + 1 + lags - 1:cut + 1 + lags])
    assert predictor.converged
