"""Deck-motion prediction: what the USV knows of its pad now and over the next N steps.

The USV's deck sensor (``world.sensors.deck``) delivers :class:`DeckMeasurement` samples —
pad height and vertical speed, roll and pitch, each taken at a known time and delivered a
latency later. :class:`DeckPredictor` checks them and feeds one of two cores
(``landing.deck_predictor.method``):

- ``regression`` (default, :mod:`.regression`, where the choice is argued and measured): per
  lead, the least-squares linear predictor of pad height and rate (and of roll and pitch) from
  the last seconds of all four channels, fitted on the deck's own past;
- ``oscillators``: one :class:`~.oscillators.OscillatorBank` Kalman filter per degree of
  freedom (pad height with its rate, roll, pitch) whose lines are re-identified every
  ``reidentify_every_s`` from the periodogram of the last ``window_s`` (:mod:`.spectrum`); new
  banks replay the window, so the filter's state is that of the current model on the same
  data.

Both spread their refits over the samples (a few solves, one doubling or a chunk of the
replay per sample: ``bench deck-prediction`` times the steps). Everything is a function of
the measurements delivered so far and their times, never of the query times: the predictor
is causal and two processes fed the same samples agree.

Before the first fit (``warmup_s`` of samples and then the first slices) the forecast holds
the latest sample, its band is √2 × the sample standard deviation so far, and ``converged``
is False. A missed sample: the oscillators advance without a correction (the steady-state
covariance then understates the band), the regression restarts its lags and holds until it
has them again (the simulated sensor never misses one).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable
from dataclasses import dataclass, fields

import numpy as np

from ..config.landing import DeckPredictorParams
from ..config.world import DeckSensorParams
from .oscillators import BankStack, OscillatorBank, run_to_end
from .regression import RegressionCore, fitted_after_s
from .spectrum import Lines, identify_lines

CHANNELS = ("pad_height", "pad_vertical_speed", "roll", "pitch")
"""Columns of the measurement buffer (m, m/s, rad, rad)."""
MIN_WIDTH_RESOLUTIONS = 0.05
"""Narrowest line half-width ζ, in frequency resolutions 2π/window."""


@dataclass(frozen=True)
class DeckMeasurement:
    """One deck sample, taken at ``time`` (s of the run's clock)."""

    time: float
    pad_height: float
    """z_pad (m)."""
    pad_vertical_speed: float
    """ż_pad (m/s)."""
    roll: float
    """φ_b (rad), positive lifting the left side."""
    pitch: float
    """θ_b (rad), positive lowering the bow."""

    def values(self) -> tuple[float, float, float, float]:
        return self.pad_height, self.pad_vertical_speed, self.roll, self.pitch


@dataclass(frozen=True)
class DeckForecast:
    """The pad over steps k = 0..N from step ``valid_from_step``: the record the USV sends
    and the UAV's problems take as θ (``pad_height``, ``pad_vertical_speed``, ``pad_margin``).
    Field names are a contract of the wire format: add fields, do not rename them."""

    height: np.ndarray
    """ẑ_pad[k] (m): pad height at t₀ + k·dt, t₀ the time of step ``valid_from_step``."""
    vertical_speed: np.ndarray
    """ż̂_pad[k] (m/s)."""
    tilt_deg: np.ndarray
    """Pad tilt from the vertical (deg): its expectation given the predicted roll, pitch and
    their band, :func:`expected_tilt_deg` (the held forecast: arccos(cos φ cos θ))."""
    sigma_height: np.ndarray
    """1-σ (m) of the height error."""
    sigma_vertical_speed: np.ndarray
    """1-σ (m/s) of the vertical-speed error."""
    sigma_tilt_deg: np.ndarray
    """√(σ_φ² + σ_θ²) (deg): the RMS of the roll–pitch error vector, which bounds the tilt's
    RMS error (|‖a‖ − ‖b‖| ≤ ‖a − b‖), also where the tilt is near 0."""
    dt: float
    """Spacing (s) of the entries: the receiver's sample time."""
    converged: bool
    """True once the predictor identified its model; False: a held sample (warm-up)."""
    valid_from_step: int
    """Control step of entry k = 0 (a receiver ``j`` steps later uses entries j..N)."""

    def __post_init__(self):
        arrays = [f.name for f in fields(self) if f.name not in ("dt", "converged",
                                                                  "valid_from_step")]
        sizes = {np.asarray(getattr(self, name)).shape for name in arrays}
        if len(sizes) != 1 or len(next(iter(sizes))) != 1 or not next(iter(sizes))[0]:
            raise ValueError(f"DeckForecast: arrays must be 1-D of one length, got {sizes}")
        for name in arrays:
            value = np.asarray(getattr(self, name), dtype=float)
            if not np.isfinite(value).all() or (name.startswith("sigma") and (value < 0).any()):
                raise ValueError(f"DeckForecast.{name}: must be finite"
                                 f"{' and non-negative' if name.startswith('sigma') else ''}")
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"DeckForecast.dt: must be positive, got {self.dt}")

    @property
    def horizon(self) -> int:
        """N."""
        return len(self.height) - 1


def tilt_deg(roll, pitch) -> np.ndarray:
    """Tilt from the vertical (deg) of a deck at roll φ and pitch θ (rad)."""
    return np.rad2deg(np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0)))


def expected_tilt_deg(roll, pitch, variance) -> np.ndarray:
    """E[tilt] (deg) of a deck whose roll and pitch are Gaussian about (φ̂, θ̂) (rad) with
    σ_φ² + σ_θ² = ``variance`` (rad²): √(tilt(φ̂, θ̂)² + (π/4)·variance), the Rice mean's two
    limits joined (Rayleigh √(π/4 · tr Σ) at a level mean, tilt(φ̂, θ̂) when the band is small).
    The tilt of the mean alone tends to 0 as the prediction reverts to the mean, while the
    deck keeps tilting: 5 s ahead it was worse than holding the latest tilt."""
    return np.sqrt(tilt_deg(roll, pitch) ** 2 + np.pi / 4 * np.rad2deg(1.0) ** 2 * variance)


class _Buffer:
    """The last ``capacity`` samples, oldest first: a fixed-size ring."""

    def __init__(self, capacity: int):
        self.times = np.zeros(capacity)
        self.values = np.zeros((capacity, len(CHANNELS)))
        self.capacity, self.count, self.head = capacity, 0, 0

    def push(self, time: float, values) -> None:
        self.times[self.head], self.values[self.head] = time, values
        self.head = (self.head + 1) % self.capacity
        self.count = min(self.count + 1, self.capacity)

    def ordered(self) -> tuple[np.ndarray, np.ndarray]:
        idx = (self.head - self.count + np.arange(self.count)) % self.capacity
        return self.times[idx], self.values[idx]

    def span(self) -> float:
        """Time (s) from the oldest to the newest sample."""
        first = self.times[(self.head - self.count) % self.capacity]
        return float(self.times[self.head - 1] - first) if self.count > 1 else 0.0


REPLAY_PER_SLICE = 100
"""Samples replayed through new banks per slice of an identification (~2.5 ms here)."""


class OscillatorCore:
    """The ``oscillators`` method: Kalman filters over oscillator banks for pad height, roll and
    pitch, their lines re-identified from the periodogram of the last window (module
    docstring). An identification is sliced: it advances one slice per delivered sample (a
    bank's lines, one Riccati doubling, or ``REPLAY_PER_SLICE`` samples of the replay) on a
    new set of banks while the current ones keep filtering, and replaces them when it has
    caught up with the samples delivered meanwhile — deterministic, no thread."""

    def __init__(self, params: DeckPredictorParams, sensor: DeckSensorParams,
                 noise: np.ndarray):
        self.params, self.sensor, self._noise = params, sensor, noise
        self.period = 1.0 / sensor.rate_hz
        capacity = int(np.ceil(params.window_s * sensor.rate_hz)) + 1
        self._buffer = _Buffer(capacity)
        self._columns = ((0, 1), (2,), (3,))
        self.banks, self._stack = self._new_banks()
        self.identified_at: float | None = None
        """Measurement time (s) of the newest sample of the identification in use; None while
        warming up."""
        self._next_identification = float("-inf")
        self._pending = None
        """The identification in progress (a generator advanced once per sample)."""
        self._arrived: list[tuple[float, np.ndarray]] = []
        """Samples delivered since its window was taken: it replays them too."""

    def _new_banks(self) -> tuple[tuple[OscillatorBank, ...], BankStack]:
        m, bias, noise = self.params.oscillators, self.params.bias_sigma, self._noise
        banks = (OscillatorBank(m, 2, self.period, noise[:2], bias),   # height, ż
                 OscillatorBank(m, 1, self.period, noise[2:3], bias),  # roll
                 OscillatorBank(m, 1, self.period, noise[3:4], bias))  # pitch
        return banks, BankStack(banks)

    @property
    def converged(self) -> bool:
        """True once the banks have been identified (``warmup_s`` of samples)."""
        return self.identified_at is not None

    def add(self, time: float, values: np.ndarray, missed: int) -> None:
        self._buffer.push(time, values)
        if self.converged:
            self._correct(self._stack, values, missed)
        if self._pending is not None:
            self._arrived.append((time, values))
        elif (self._buffer.span() >= self.params.warmup_s - 1e-9
              and time >= self._next_identification - 1e-9):
            self._pending, self._arrived = self._identification(), []
            self._next_identification = time + self.params.reidentify_every_s
        if self._pending is not None and not self.params.sliced:
            run_to_end(self._pending)
            self._pending = None
        elif self._pending is not None:
            try:
                next(self._pending)
            except StopIteration:
                self._pending = None

    def _correct(self, stack: BankStack, values: np.ndarray, missed: int = 0) -> None:
        for _ in range(max(missed, 0)):
            stack.predict_only()
        stack.update(values)

    def _identification(self):
        """Identify new banks from the window, replay it and the samples delivered since
        through them, then put them in use (a generator: one slice per ``next``)."""
        times, values = self._buffer.ordered()
        banks, stack = self._new_banks()
        scale = self.params.process_noise_scale
        # A line's memory 1/ζ is at most ~3 windows: a pure tone is trusted, not forever.
        min_width = MIN_WIDTH_RESOLUTIONS * 2 * np.pi / max(times[-1] - times[0], self.period)
        for bank, cols in zip(banks, self._columns):
            x = values[:, cols[0]]
            rate = values[:, cols[1]] if len(cols) > 1 else None
            lines = identify_lines(x, self.sensor.rate_hz, self.params.oscillators,
                                   self._noise[cols[0]] ** 2, min_width, rate,
                                   self._noise[cols[-1]] ** 2)
            yield
            yield from bank.configure_steps(Lines(lines.omega, lines.power,
                                                  lines.width * scale), float(x.mean()))
        stack.assemble()
        last, replayed = times[0], 0
        samples = zip(times[1:], values[1:])
        # A list's iterator also yields what is appended while it runs: the replay ends
        # when it has caught up with the samples delivered during the identification.
        for time, value in itertools.chain(samples, self._arrived):
            self._correct(stack, value, int(round((time - last) / self.period)) - 1)
            last, replayed = time, replayed + 1
            if replayed % REPLAY_PER_SLICE == 0:
                yield
        self.banks, self._stack = banks, stack
        self.identified_at = float(times[-1])

    def predict(self, lead: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(mean, variance), each 4 × len(lead): pad height, vertical speed, roll, pitch."""
        (height, speed), (var_h, var_v) = self.banks[0].forecast(lead)
        (roll,), (var_r,) = self.banks[1].forecast(lead)
        (pitch,), (var_p,) = self.banks[2].forecast(lead)
        return (np.vstack([height, speed, roll, pitch]),
                np.vstack([var_h, var_v, var_r, var_p]))


HISTORY_LIMIT_S = 600.0
"""The longest deck history worth keeping (``world.sensors.deck.history_s``'s bound too)."""


def history_needed_s(params: DeckPredictorParams) -> float:
    """The deck history (s) the configured method wants before the run, capped at
    ``HISTORY_LIMIT_S``: ``regression``, until its long model has fitted every lead
    (:func:`~.regression.fitted_after_s`); ``oscillators``, the first identification's warm-up
    and its next re-identification, at most the window."""
    if params.method == "regression":
        return min(fitted_after_s(params), HISTORY_LIMIT_S)
    return min(params.warmup_s + params.reidentify_every_s, params.window_s)


class DeckPredictor:
    """The USV's deck-motion predictor: ``landing.deck_predictor.method`` picks the core
    (module docstring); this class checks the samples, warms up and builds the forecast."""

    def __init__(self, params: DeckPredictorParams, sensor: DeckSensorParams):
        self.params, self.sensor = params, sensor
        self.period = 1.0 / sensor.rate_hz
        attitude = np.deg2rad(sensor.attitude_sigma_deg)
        self._noise = np.array([sensor.heave_sigma_m, sensor.vertical_speed_sigma_mps,
                                attitude, attitude])
        self.core = (RegressionCore(params, sensor.rate_hz) if params.method == "regression"
                     else OscillatorCore(params, sensor, self._noise))
        self._latest: DeckMeasurement | None = None
        self._count, self._mean, self._square = 0, np.zeros(4), np.zeros(4)
        """Welford's running moments of all samples: the warm-up band."""

    @property
    def converged(self) -> bool:
        """True once the core has identified (or fitted) its model."""
        return self.core.converged

    @property
    def latest(self) -> DeckMeasurement | None:
        """The newest sample delivered."""
        return self._latest

    def update(self, samples: Iterable[DeckMeasurement]) -> None:
        """Take delivered samples (in order of time; each newer than the last)."""
        for sample in samples:
            self._add(sample)

    def _add(self, sample: DeckMeasurement) -> None:
        values = np.array(sample.values(), dtype=float)
        if not (np.isfinite(sample.time) and np.isfinite(values).all()):
            raise ValueError(f"deck sample at t = {sample.time}: values must be finite")
        last = self._latest
        if last is not None and sample.time <= last.time:
            raise ValueError(f"deck sample at t = {sample.time:g} s is not newer than the "
                             f"last one ({last.time:g} s)")
        missed = 0 if last is None else int(round((sample.time - last.time) / self.period)) - 1
        self._latest = sample
        self._count += 1
        delta = values - self._mean
        self._mean += delta / self._count
        self._square += delta * (values - self._mean)
        self.core.add(sample.time, values, missed)

    def forecast(self, step: int, time: float, horizon: int, dt: float) -> DeckForecast | None:
        """The pad at ``time`` + k·dt, k = 0..horizon (``time`` the clock of ``step``);
        None before the first sample arrived."""
        if self._latest is None:
            return None
        if not self.converged:
            return self._held(step, horizon, dt)
        lead = time - self._latest.time + dt * np.arange(horizon + 1)
        (height, speed, roll, pitch), (var_h, var_v, var_r, var_p) = self.core.predict(lead)
        return DeckForecast(height, speed, expected_tilt_deg(roll, pitch, var_r + var_p),
                            np.sqrt(var_h),
                            np.sqrt(var_v), np.rad2deg(np.sqrt(var_r + var_p)), dt, True, step)

    def _held(self, step: int, horizon: int, dt: float) -> DeckForecast:
        std = np.sqrt(self._square / self._count) if self._count > 1 else self._noise
        sigma = np.maximum(np.sqrt(2.0) * std, self._noise)
        ones = np.ones(horizon + 1)
        h, w, roll, pitch = self._latest.values()
        return DeckForecast(h * ones, w * ones, tilt_deg(roll, pitch) * ones, sigma[0] * ones,
                            sigma[1] * ones, np.rad2deg(np.hypot(sigma[2], sigma[3])) * ones,
                            dt, False, step)


def held_forecast(sample: DeckMeasurement, step: int, horizon: int, dt: float) -> DeckForecast:
    """The naive prediction: the deck holds the state of ``sample`` (zero bands)."""
    ones, zeros = np.ones(horizon + 1), np.zeros(horizon + 1)
    return DeckForecast(sample.pad_height * ones, sample.pad_vertical_speed * ones,
                        tilt_deg(sample.roll, sample.pitch) * ones, zeros, zeros, zeros, dt,
                        False, step)
