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

import time
from dataclasses import dataclass
from typing import get_args

import numpy as np

from ..config import Config
from ..config.landing import DeckPredictorParams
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
METHODS: tuple[str, ...] = get_args(DeckPredictorParams.model_fields["method"].annotation)
"""``landing.deck_predictor.method`` values, compared side by side."""
NAIVE = "naive"


@dataclass(frozen=True)
class Errors:
    """RMS errors per quantity (rows) and lead (columns)."""

    predictor: dict[str, np.ndarray]
    """Per ``landing.deck_predictor.method``."""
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
                   start_s: float, every_s: float, methods: tuple[str, ...] | None = None
                   ) -> tuple[dict[str, np.ndarray], np.ndarray, int]:
    """Sums of squared errors (quantity × lead) of each predictor method (default: the
    config's) and of naive over one run; ``truth`` is the source the sensor samples."""
    dt = config.sample_time
    leads = np.round(np.asarray(LEADS_S) / dt).astype(int)
    methods = methods or (config.landing.deck_predictor.method,)
    predictors = {m: DeckPredictor(config.landing.deck_predictor.model_copy(
        update={"method": m}), config.world.sensors.deck) for m in methods}
    every = max(1, int(round(every_s / dt)))
    sums = {m: np.zeros((3, leads.size)) for m in (*methods, NAIVE)}
    count = 0
    for step in range(int(round(duration_s / dt)) + 1):
        t = step * dt
        samples = sensor.read(t)
        for predictor in predictors.values():
            predictor.update(samples)
        latest = next(iter(predictors.values())).latest
        if t < start_s - 1e-9 or step % every or latest is None:
            continue
        forecasts = {m: p.forecast(step, t, int(leads[-1]), dt) for m, p in predictors.items()}
        forecasts[NAIVE] = held_forecast(latest, step, int(leads[-1]), dt)
        deck = truth.deck(t + leads * dt)
        actual = (deck.pad_height, deck.pad_vertical_speed, tilt_deg(deck.roll, deck.pitch))
        for name, f in forecasts.items():
            for q, quantity in enumerate(QUANTITIES):
                sums[name][q] += (getattr(f, quantity)[leads] - actual[q]) ** 2
        count += 1
    naive = sums.pop(NAIVE)
    return sums, naive, count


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
                     start_s: float, every_s: float, progress=None,
                     methods: tuple[str, ...] = METHODS) -> Errors:
    """RMS errors over ``seeds`` runs (seeds 0..seeds−1) of one sea state, per method."""
    sums = {m: np.zeros((3, len(LEADS_S))) for m in (*methods, NAIVE)}
    oracle, count = [], 0
    for seed in range(seeds):
        run = sea_state_config(config, sea_state, seed)
        sea, _ = run_sea(run, run.world)
        predicted, naive, n = squared_errors(run, run_deck_sensor(run, run.world), sea,
                                             duration_s, start_s, every_s, methods)
        for m in methods:
            sums[m] += predicted[m]
        sums[NAIVE] += naive
        count += n
        bound = oracle_errors(run, sea)
        if bound is not None:
            oracle.append(bound**2)
        if progress is not None:
            progress()
    rms = {m: np.sqrt(s / max(count, 1)) for m, s in sums.items()}
    bound = None
    if len(oracle) == seeds:
        bound = np.vstack([np.sqrt(np.mean(oracle, axis=0)), np.full(len(LEADS_S), np.nan)])
    naive = rms.pop(NAIVE)
    return Errors(rms, naive, bound, count)


def format_table(results: dict[int, Errors]) -> str:
    """Markdown: one row per sea state and quantity; each cell the methods' errors, then
    naive's (the oracle's)."""
    methods = list(next(iter(results.values())).predictor)
    head = "| sea state | H_s (m) | T_p (s) | RMS error of | " + " | ".join(
        f"{lead:g} s ahead" for lead in LEADS_S) + " |"
    lines = [f"cells: {' / '.join(methods)} / naive (linear oracle)", "", head,
             "|" + "---|" * (4 + len(LEADS_S))]
    for state, errors in results.items():
        hs, tp = SEA_STATES[state]
        for q, name in enumerate(QUANTITIES):
            cells = []
            for j in range(len(LEADS_S)):
                cell = " / ".join(f"{errors.predictor[m][q, j]:.3f}" for m in methods)
                cell += f" / {errors.naive[q, j]:.3f}"
                if errors.oracle is not None and np.isfinite(errors.oracle[q, j]):
                    cell += f" ({errors.oracle[q, j]:.3f})"
                cells.append(cell)
            lines.append(f"| {state} | {hs:g} | {tp:g} | {name} ({UNITS[name]}) | "
                         + " | ".join(cells) + " |")
    return "\n".join(lines)


def target_summary(results: dict[int, Errors]) -> str:
    """The issue's two predictor targets, met or not, with the margins, per method."""
    out = []
    for method in next(iter(results.values())).predictor:
        if 4 in results:
            e = results[4]
            j = LEADS_S.index(2.0)
            v = e.predictor[method][1, j]
            oracle = "" if e.oracle is None else f"; linear oracle {e.oracle[1, j]:.3f} m/s"
            out.append(f"{method}: sea state 4, vertical speed 2 s ahead: {v:.3f} m/s (target "
                       f"≤ 0.1: {'met' if v <= 0.1 else f'missed by {v - 0.1:.3f}'}{oracle})")
        worse = [f"SS{s} {QUANTITIES[q]} {LEADS_S[j]:g} s" for s, e in results.items()
                 for q in range(3) for j in range(len(LEADS_S))
                 if e.predictor[method][q, j] >= e.naive[q, j]]
        out.append(f"{method}: better than naive at every horizon: "
                   + ("yes" if not worse else "no — " + ", ".join(worse)))
    return "\n".join(out)


def step_costs(config: Config, method: str, sea_state: int, seconds: float,
               horizon: int) -> np.ndarray:
    """CPU time (s) of this process — other load on the machine not counted — of each
    control step's ``update`` + ``forecast`` (``horizon`` + 1 entries) of one method over
    ``seconds`` of a sea state's deck (seed 0), the sensor's ``history_s`` delivered at the
    first step as in a run."""
    run = sea_state_config(config, sea_state, 0)
    sensor = run_deck_sensor(run, run.world)
    predictor = DeckPredictor(run.landing.deck_predictor.model_copy(update={"method": method}),
                              run.world.sensors.deck)
    dt = run.sample_time
    steps = int(round(seconds / dt)) + 1
    samples = [sensor.read(step * dt) for step in range(steps)]  # the sea is not timed
    costs = np.empty(steps)
    for step in range(steps):
        start = time.process_time()
        predictor.update(samples[step])
        predictor.forecast(step, step * dt, horizon, dt)
        costs[step] = time.process_time() - start
    return costs


def format_costs(costs: dict[str, np.ndarray], sea_state: int, seconds: float,
                 horizon: int) -> str:
    """Markdown: per method the per-step cost's median, p99 and max (ms)."""
    lines = [f"per-step cost of update + forecast ({horizon + 1} entries), sea state "
             f"{sea_state}, {seconds:g} s:", "",
             "| method | steps | median (ms) | p99 (ms) | max (ms) |", "|---|---|---|---|---|"]
    for method, c in costs.items():
        ms = 1e3 * c
        lines.append(f"| {method} | {c.size} | {np.median(ms):.3f} | "
                     f"{np.percentile(ms, 99):.3f} | {ms.max():.3f} |")
    return "\n".join(lines)
