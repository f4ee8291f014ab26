"""``bench deck-prediction``: how well the USV predicts its pad, per sea state and lead time.

For each sea state 1–5 (H_s, T_p as in ``configs/campaigns/sea-states.yaml``; sea state 5:
H_s 3.25 m, T_p = 4.3 √H_s ≈ 7.8 s, as WORLD.md's wind sea) and each seed, the run's deck
sensor feeds the predictor at the controller's sample time; every ``every_s`` after
``start_s`` the forecast is compared with the sea's truth 0.5, 1, 2, 3 and 5 s ahead, and so is
the naive prediction "the deck holds the state of its latest sample". RMS over forecasts and
seeds of pad height, vertical speed and tilt.

The third figure (height and vertical speed) is an oracle no predictor can be: the best
*linear* prediction from 20 s of the same samples at 10 Hz given the sea's true spectrum (the
realized components' variances and encounter frequencies), its ensemble RMS error. A target
below it cannot be met by a linear predictor fed this sensor, whatever its identification.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import Config
from ..estimation import DeckPredictor, held_forecast
from ..estimation.deck import tilt_deg
from ..world.deck_sensor import DeckSensor, run_deck_sensor
from ..world.vehicles import run_sea

SEA_STATES = {1: (0.1, 1.4), 2: (0.3, 2.3), 3: (0.9, 4.0), 4: (1.9, 6.0), 5: (3.25, 7.8)}
"""Sea state ──► (H_s (m), T_p (s)); waves towards 45°, as in the sea-states campaign."""
LEADS_S = (0.5, 1.0, 2.0, 3.0, 5.0)
QUANTITIES = ("height", "vertical_speed", "tilt_deg")
UNITS = {"height": "m", "vertical_speed": "m/s", "tilt_deg": "deg"}
ORACLE_WINDOW_S, ORACLE_RATE_HZ = 20.0, 10.0


@dataclass(frozen=True)
class Errors:
    """RMS errors per quantity (rows) and lead (columns)."""

    predictor: np.ndarray
    naive: np.ndarray
    oracle: np.ndarray | None
    """Height and vertical speed only (NaN for tilt); None when not computed."""
    forecasts: int


def sea_state_config(config: Config, sea_state: int, seed: int) -> Config:
    hs, tp = SEA_STATES[sea_state]
    return config.with_overrides({"seed": seed, "world.seed": None,
                                  "world.sea.significant_wave_height_m": hs,
                                  "world.sea.peak_period_s": tp,
                                  "world.sea.direction_deg": 45.0})


def squared_errors(config: Config, sensor: DeckSensor, truth, duration_s: float,
                   start_s: float, every_s: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Sums of squared errors (quantity × lead) of predictor and naive over one run; ``truth``
    is the source the sensor samples."""
    dt = config.sample_time
    leads = np.round(np.asarray(LEADS_S) / dt).astype(int)
    predictor = DeckPredictor(config.landing.deck_predictor, config.world.sensors.deck)
    every = max(1, int(round(every_s / dt)))
    sums = [np.zeros((3, leads.size)), np.zeros((3, leads.size))]
    count = 0
    for step in range(int(round(duration_s / dt)) + 1):
        t = step * dt
        predictor.update(sensor.read(t))
        if t < start_s - 1e-9 or step % every or predictor.latest is None:
            continue
        forecast = predictor.forecast(step, t, int(leads[-1]), dt)
        naive = held_forecast(predictor.latest, step, int(leads[-1]), dt)
        deck = truth.deck(t + leads * dt)
        actual = (deck.pad_height, deck.pad_vertical_speed, tilt_deg(deck.roll, deck.pitch))
        for total, f in zip(sums, (forecast, naive)):
            for q, name in enumerate(QUANTITIES):
                total[q] += (getattr(f, name)[leads] - actual[q]) ** 2
        count += 1
    return sums[0], sums[1], count


def _cov(sea, a: np.ndarray, b: np.ndarray, da: int, db: int) -> np.ndarray:
    """Covariance of the da-th derivative of the heave at times a with the db-th at b."""
    var, w = sea.amplitude**2 / 2 * sea.params.heave_gain**2, sea.encounter
    arg = np.multiply.outer(np.subtract.outer(a, b), w)
    if da == db:
        return np.cos(arg) @ (var * w ** (2 * da))
    sign = -1.0 if da == 1 else 1.0
    return sign * (np.sin(arg) @ (var * w))


def oracle_errors(config: Config, sea) -> np.ndarray | None:
    """Ensemble RMS error (2 × lead) of the best linear prediction of pad height and vertical
    speed from 20 s of the deck sensor's samples at 10 Hz, knowing the true spectrum; None
    when the pad is off the centre of motion (its spectrum then mixes roll and pitch)."""
    if any(config.world.sea.pad_lever_arm_m[:2]):
        return None
    deck = config.world.sensors.deck
    past = -deck.latency_s - np.arange(int(ORACLE_WINDOW_S * ORACLE_RATE_HZ)) / ORACLE_RATE_HZ
    noise = np.eye(past.size)
    cov = np.block([[_cov(sea, past, past, 0, 0) + deck.heave_sigma_m**2 * noise,
                     _cov(sea, past, past, 0, 1)],
                    [_cov(sea, past, past, 1, 0),
                     _cov(sea, past, past, 1, 1) + deck.vertical_speed_sigma_mps**2 * noise]])
    out = np.zeros((2, len(LEADS_S)))
    for j, lead in enumerate(LEADS_S):
        at = np.array([lead])
        for d in (0, 1):
            c = np.concatenate([_cov(sea, at, past, d, 0)[0], _cov(sea, at, past, d, 1)[0]])
            prior = float(_cov(sea, at, at, d, d)[0, 0])
            out[d, j] = np.sqrt(max(prior - c @ np.linalg.solve(cov, c), 0.0))
    return out


def sea_state_errors(config: Config, sea_state: int, seeds: int, duration_s: float,
                     start_s: float, every_s: float, progress=None) -> Errors:
    """RMS errors over ``seeds`` runs (seeds 0..seeds−1) of one sea state."""
    sums = [np.zeros((3, len(LEADS_S))), np.zeros((3, len(LEADS_S)))]
    oracle, count = [], 0
    for seed in range(seeds):
        run = sea_state_config(config, sea_state, seed)
        sea, _ = run_sea(run, run.world)
        predicted, naive, n = squared_errors(run, run_deck_sensor(run, run.world), sea,
                                             duration_s, start_s, every_s)
        sums[0] += predicted
        sums[1] += naive
        count += n
        bound = oracle_errors(run, sea)
        if bound is not None:
            oracle.append(bound**2)
        if progress is not None:
            progress()
    rms = [np.sqrt(s / max(count, 1)) for s in sums]
    bound = None
    if len(oracle) == seeds:
        bound = np.vstack([np.sqrt(np.mean(oracle, axis=0)), np.full(len(LEADS_S), np.nan)])
    return Errors(rms[0], rms[1], bound, count)


def format_table(results: dict[int, Errors]) -> str:
    """Markdown: one row per sea state and quantity; each cell predictor / naive (oracle)."""
    head = "| sea state | H_s (m) | T_p (s) | RMS error of | " + " | ".join(
        f"{lead:g} s ahead" for lead in LEADS_S) + " |"
    lines = [head, "|" + "---|" * (4 + len(LEADS_S))]
    for state, errors in results.items():
        hs, tp = SEA_STATES[state]
        for q, name in enumerate(QUANTITIES):
            cells = []
            for j in range(len(LEADS_S)):
                cell = f"{errors.predictor[q, j]:.3f} / {errors.naive[q, j]:.3f}"
                if errors.oracle is not None and np.isfinite(errors.oracle[q, j]):
                    cell += f" ({errors.oracle[q, j]:.3f})"
                cells.append(cell)
            lines.append(f"| {state} | {hs:g} | {tp:g} | {name} ({UNITS[name]}) | "
                         + " | ".join(cells) + " |")
    return "\n".join(lines)


def target_summary(results: dict[int, Errors]) -> str:
    """The issue's two predictor targets, met or not, with the margins."""
    out = []
    if 4 in results:
        e = results[4]
        j = LEADS_S.index(2.0)
        v = e.predictor[1, j]
        oracle = "" if e.oracle is None else f"; linear oracle {e.oracle[1, j]:.3f} m/s"
        out.append(f"sea state 4, vertical speed 2 s ahead: {v:.3f} m/s (target ≤ 0.1: "
                   f"{'met' if v <= 0.1 else f'missed by {v - 0.1:.3f}'}{oracle})")
    worse = [f"SS{s} {QUANTITIES[q]} {LEADS_S[j]:g} s" for s, e in results.items()
             for q in range(3) for j in range(len(LEADS_S)) if e.predictor[q, j] >= e.naive[q, j]]
    out.append("better than naive at every horizon: " + ("yes" if not worse else
                                                          "no — " + ", ".join(worse)))
    return "\n".join(out)
