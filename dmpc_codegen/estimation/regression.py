"""Direct multi-lead least squares: the best linear predictor of the deck, fitted on its own past.

Why this and not a spectral model. A deck in a sea is a continuous spectrum realized by many
unresolvable sinusoids; what limits its prediction a few seconds ahead is the sensor's noise,
not a model order (``bench deck-prediction``'s oracle, which knows the true spectrum: sea
state 4, vertical speed 2 s ahead, 0.135 m/s from 20 s of height and rate at 10 Hz, 0.104
from 10 s at 50 Hz, ≈ 0.004 without noise). The optimal linear predictor from the last L
seconds is a fixed linear map of those samples, one per lead; this module estimates that map
directly from the stream, with no spectrum in between, so there is nothing to mis-identify,
and it can use every channel: roll and pitch are the slopes of the same waves that heave the
pad, measured with their own noise, so they carry information about the heave that its own
samples do not (measured, sea state 4, 2 seeds scored 60–180 s, vertical speed 2 s ahead:
periodogram comb of 32 oscillators 0.209 m/s; this with its own two channels 0.134; with all
four 0.081). An AR model iterated forward predicted as well as the direct fit in a prototype,
but the direct fit gives each lead's error variance as its residual: the forecast's band.

Method. The 50 Hz samples are averaged in blocks of M (to ``regression_hz``, 5 Hz: the block
mean keeps the in-band information — its noise density equals the raw samples' — at a tenth
of the rate; it scales a tone by sinc(ωΔ/2), < 2 % below 3 rad/s). Per pair of channels
(pad height with its rate; roll with pitch) the regressor r(n) is the last p block means of
the input channels and a 1; lead j (j·Δ after block n, Δ = M / rate) is predicted as
r(n)ᵀ β_j. Statistics with exponential forgetting (memory ``memory_s``) are updated once per
block: per lead C_j = Σ λ^age r(n−j) y(n)ᵀ over the pairs whose target has arrived, and the
regressors' Gram, whose value j blocks ago is exactly lead j's (a ring of them): β_j =
(G_j/w_j + εI)⁻¹ C_j/w_j, ε a ridge relative to the mean diagonal. Its residual times Akaike's
final prediction error factor (w + n)/(w − n) is the band. Two models per pair: a long one
(``lags_s`` of all four channels) and a warm-up one (``warmup_lags_s`` of its own two, a
larger ridge) that has enough pairs sooner; per lead and channel the forecast takes the lower
estimated error of the two and of the mean. A refit of one lead is one n×n solve (n = 161
and 41 by default); the refits run round-robin, a few per block, a round per
``reidentify_every_s``; a block update costs n² + 2n(J+1) products per model and a forecast
one n × 2(J+1) product: fixed sizes, no iteration, the same loops in C.

Costs, not hidden: the statistics of the long model take (J+1)·n² floats (≈ 8.7 MB per pair
at the defaults), and with a 600 s memory a sea that changes is learnt over minutes.
"""

from __future__ import annotations

import numpy as np

MIN_PAIRS_PER_UNKNOWN = 1.5
"""A lead is fitted once its pairs' weight reaches this × the regressor's size; until then it
is predicted by the mean with the signal's spread (the predictor knows nothing better)."""


def fitted_after_s(params) -> float:
    """Seconds of samples after which every lead of the long model has been fitted, its first
    refit round included (``landing.deck_predictor``'s sizes): the lags and the longest lead
    come before the first pair, then ``MIN_PAIRS_PER_UNKNOWN`` × n pairs of forgetting weight
    (at the defaults 71 s; all leads were fitted after 68 s of samples, measured). inf if the
    memory is too short to ever reach that weight."""
    step = 1.0 / params.regression_hz
    unknowns = (4 if params.cross_channels else 2) * max(2, round(params.lags_s / step)) + 1
    forgetting = float(np.exp(-step / params.memory_s))
    deficit = MIN_PAIRS_PER_UNKNOWN * unknowns * (1.0 - forgetting)
    if deficit >= 1.0:
        return float("inf")
    pairs = np.log1p(-deficit) / np.log(forgetting)
    return params.lags_s + params.max_lead_s + float(pairs) * step + params.reidentify_every_s


def fpe_factor(weight, unknowns: int):
    """(w + n)/(w − n): Akaike's final prediction error over the in-sample residual."""
    weight = np.asarray(weight, dtype=float)
    return (weight + unknowns) / np.maximum(weight - unknowns, 1e-9)


class LaggedRegression:
    """Two channels, predicted at leads j·Δ (j = 0..``leads``) from their last ``lags`` values."""

    def __init__(self, lags: int, leads: int, forgetting: float, ridge: float,
                 inputs: int = 2):
        self.p, self.leads, self.forgetting, self.ridge = lags, leads, forgetting, ridge
        self.inputs = inputs
        """Channels in the regressor: the two predicted first, then any others."""
        self.n = inputs * lags + 1
        self.history = np.zeros((lags + leads, inputs))
        """Block means, newest first (in C a ring)."""
        self.count = 0
        """Block means pushed since the last reset of the history (a gap in the samples)."""
        self._index = np.arange(leads + 1)[:, None] + np.arange(lags)[None, :]
        self.grams = np.zeros((leads + 1, self.n, self.n))
        """G(n − j) for j = 0..leads, a ring (``_gram_head`` the newest): lead j's pairs
        (r(m), y(m + j)) have exactly the regressors, and weights, of the Gram j blocks ago."""
        self._gram_head = 0
        self.cross = np.zeros((leads + 1, self.n, 2))
        self.energy, self.pair_weight = np.zeros((leads + 1, 2)), np.zeros(leads + 1)
        self.moment_weight, self.sums = 0.0, np.zeros((2, 2))
        """Σλ^age and Σλ^age·(y, y²) of both channels: their mean and spread."""
        self.beta = np.zeros((leads + 1, self.n, 2))
        self.variance = np.zeros((leads + 1, 2))
        self.valid = np.zeros(leads + 1, dtype=bool)
        """Lead j has been fitted (with enough pairs)."""

    def reset_history(self) -> None:
        """A gap in the samples: the lags restart (the statistics are kept)."""
        self.count = 0

    def regressors(self, history: np.ndarray) -> np.ndarray:
        """(leads + 1) × n: row j is r(n − j) from ``history`` (newest first)."""
        lagged = history[self._index]
        return np.concatenate([lagged[:, :, c] for c in range(self.inputs)]
                              + [np.ones((self.leads + 1, 1))], axis=1)

    def push(self, block: np.ndarray) -> None:
        """One block mean of the input channels: O(n² + n·leads)."""
        lam = self.forgetting
        self.history[1:] = self.history[:-1]
        self.history[0] = block
        y = block[:2]
        self.count += 1
        self.moment_weight = lam * self.moment_weight + 1.0
        self.sums[0] = lam * self.sums[0] + y
        self.sums[1] = lam * self.sums[1] + y * y
        previous = self.grams[self._gram_head]
        self._gram_head = (self._gram_head + 1) % (self.leads + 1)
        gram = self.grams[self._gram_head]
        np.multiply(previous, lam, out=gram)
        self.cross *= lam
        self.energy *= lam
        self.pair_weight *= lam
        if self.count < self.p:
            return
        rows = self.regressors(self.history)
        gram += np.outer(rows[0], rows[0])
        ready = min(self.count - self.p + 1, self.leads + 1)  # r(n − j) exists for j < ready
        self.cross[:ready] += rows[:ready, :, None] * y[None, None, :]
        self.energy[:ready] += y * y
        self.pair_weight[:ready] += 1.0

    def mean(self) -> tuple[np.ndarray, np.ndarray]:
        """(mean, variance) of both channels (forgetting-weighted)."""
        w = max(self.moment_weight, 1e-300)
        mean = self.sums[0] / w
        return mean, np.maximum(self.sums[1] / w - mean**2, 0.0)

    def fit(self, lead: int) -> bool:
        """Refit lead j from its pairs: one n×n solve with two right-hand sides; False (and
        the lead unused) while it has too few pairs."""
        weight = self.pair_weight[lead]
        if weight < MIN_PAIRS_PER_UNKNOWN * self.n:
            self.valid[lead] = False
            return False
        gram = self.grams[(self._gram_head - lead) % (self.leads + 1)] / weight
        cross = self.cross[lead] / weight
        regularized = gram + self.ridge * np.trace(gram) / self.n * np.eye(self.n)
        beta = np.linalg.solve(regularized, cross)
        # Residual per channel: E − 2 βᵀc + βᵀ G β (exact with the ridge). Akaike's final
        # prediction error: the in-sample residual understates the error on new data by
        # (w − n)/(w + n) — the band, and the choice between models (RegressionCore).
        residual = self.energy[lead] / weight + np.sum(beta * (gram @ beta - 2 * cross), axis=0)
        self.beta[lead] = beta
        self.variance[lead] = np.maximum(residual, 0.0) * fpe_factor(weight, self.n)
        self.valid[lead] = True
        return True

    def poles(self) -> np.ndarray:
        """Eigenvalues of the fitted one-block-ahead model's companion matrix (a VAR(p) of
        both channels): what the fit found, e^{(−ζ ± iω)Δ} per line (diagnostics)."""
        if self.inputs != 2:
            raise ValueError("poles: a model of its own two channels only")
        beta = self.beta[1]
        companion = np.zeros((2 * self.p, 2 * self.p))
        for lag in range(self.p):
            companion[:2, 2 * lag:2 * lag + 2] = beta[[lag, self.p + lag]].T
        companion[2:, :-2] = np.eye(2 * self.p - 2)
        return np.linalg.eigvals(companion)

    def predict(self, history: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(mean, variance), each (leads + 1) × 2, of the channels at leads 0..J after the
        newest block of ``history`` (p block means, newest first); unfitted leads: the mean
        and the signal's variance."""
        mean, variance = self.mean()
        r = np.concatenate([history[:self.p, c] for c in range(self.inputs)] + [[1.0]])
        out = np.einsum("n,jnc->jc", r, self.beta)
        out[~self.valid] = mean
        var = self.variance.copy()
        var[~self.valid] = variance
        return out, var


def hermite(values: np.ndarray, slopes: np.ndarray, step: float, u: np.ndarray) -> np.ndarray:
    """The cubic Hermite interpolant through ``values`` with ``slopes`` (per unit of time) on
    the grid j·``step``, at grid positions ``u`` (clipped to the grid)."""
    u = np.clip(u, 0.0, values.size - 1)
    j = np.minimum(np.floor(u).astype(int), values.size - 2)
    s = u - j
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return (h00 * values[j] + h10 * step * slopes[j] + h01 * values[j + 1]
            + h11 * step * slopes[j + 1])


CHANNEL_ORDER = (np.array([0, 1, 2, 3]), np.array([2, 3, 0, 1]))
"""The regressor's channels per pair (height, rate; roll, pitch): its own two first."""


class RegressionCore:
    """The deck predictor's ``regression`` method: pad height with its rate, and roll with
    pitch, each a :class:`LaggedRegression` on block means of the samples (module docstring).
    Fed every sample in order; the refits are sliced over the block means (a few leads at
    each), so they are a function of the samples alone and no step pays for all of them."""

    def __init__(self, params, rate_hz: float):
        self.rate = rate_hz
        self.block = max(1, int(round(rate_hz / params.regression_hz)))
        self.step = self.block / rate_hz
        """Δ (s): the spacing of the block means and of the fitted leads."""
        lags = [max(2, int(round(span / self.step)))
                for span in (params.warmup_lags_s, params.lags_s)]
        self.lags = lags[-1]
        leads = int(np.ceil(params.max_lead_s / self.step)) + 1
        forgetting = float(np.exp(-self.step / params.memory_s))
        self.inputs = 4 if params.cross_channels else 2
        # The warm-up model sees its own two channels only: fewer unknowns, fitted sooner.
        spans = ((lags[0], 2, params.warmup_ridge), (lags[-1], self.inputs, params.ridge))
        self.models = tuple(tuple(LaggedRegression(p, leads, forgetting, ridge, inputs)
                                  for p, inputs, ridge in spans) for _ in range(2))
        """Per pair of channels (height and rate; roll and pitch), one regression per lag
        span: the short one is usable sooner, the long one predicts better once fitted."""
        self.raw = np.zeros((self.lags * self.block, 4))
        """The last p·M samples (a ring; ``head`` the next slot): the query's regressor."""
        self.head, self.raw_count = 0, 0
        self._block_sum, self._block_count = np.zeros(4), 0
        self.warmup = params.warmup_s
        self._first: float | None = None
        self._jobs = [(model, lead) for lead in range(leads + 1) for model in self._all()]
        """Every (model, lead) fit, refitted in turn: ``_per_block`` of them at each block
        mean, so a whole round takes ``reidentify_every_s`` and no step does it at once."""
        blocks = max(1, int(round(params.reidentify_every_s / self.step)))
        self._per_block = int(np.ceil(len(self._jobs) / blocks))
        self._cursor = 0

    @property
    def converged(self) -> bool:
        """Both pairs of channels have a fitted lead, and the last p·M samples are contiguous
        (no gap since)."""
        return (self.raw_count >= self.raw.shape[0]
                and all(any(m.valid.any() for m in models) for models in self.models))

    def add(self, time: float, values: np.ndarray, missed: int) -> None:
        """The next sample; ``missed`` samples were lost before it (the lags restart)."""
        if missed > 0:
            self.raw_count, self._block_count = 0, 0
            self._block_sum[:] = 0.0
            for model in self._all():
                model.reset_history()
        if self._first is None:
            self._first = time
        self.raw[self.head] = values
        self.head = (self.head + 1) % self.raw.shape[0]
        self.raw_count = min(self.raw_count + 1, self.raw.shape[0])
        self._block_sum += values
        self._block_count += 1
        if self._block_count < self.block:
            return
        mean = self._block_sum / self.block
        self._block_sum[:], self._block_count = 0.0, 0
        for k, models in enumerate(self.models):
            for model in models:
                model.push(mean[CHANNEL_ORDER[k][:model.inputs]])
        if time - self._first >= self.warmup - 1e-9:
            self._refit_slice()

    def _refit_slice(self) -> None:
        for _ in range(self._per_block):
            model, lead = self._jobs[self._cursor]
            model.fit(lead)
            self._cursor = (self._cursor + 1) % len(self._jobs)

    def _all(self):
        return [model for models in self.models for model in models]

    def _query_history(self) -> np.ndarray:
        """p × 4 block means of the last p·M samples, newest first."""
        idx = (self.head + np.arange(self.raw.shape[0])) % self.raw.shape[0]
        blocks = self.raw[idx].reshape(self.lags, self.block, 4).mean(axis=1)
        return blocks[::-1]

    def predict(self, lead: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(mean, variance), each 4 × len(lead), of pad height, vertical speed, roll and pitch
        ``lead`` seconds after the newest sample."""
        history = self._query_history()
        # Lead 0 is the newest block's centre, (M − 1)/2 samples before the newest sample.
        u = (np.asarray(lead, dtype=float) + (self.block - 1) / (2 * self.rate)) / self.step
        mean, var = np.empty((4, u.size)), np.empty((4, u.size))
        for k, models in enumerate(self.models):
            grid, grid_var = _best(models, history[:, CHANNEL_ORDER[k]])
            slopes = np.gradient(grid, self.step, axis=0)
            if k == 0:
                slopes[:, 0] = grid[:, 1]  # the height's slope is its predicted rate
            leads = models[0].leads
            beyond = u > leads
            signal_mean, signal_var = models[0].mean()
            for c in range(2):
                row = 2 * k + c
                mean[row] = hermite(grid[:, c], slopes[:, c], self.step, u)
                var[row] = np.interp(u, np.arange(leads + 1), grid_var[:, c])
                mean[row, beyond], var[row, beyond] = signal_mean[c], signal_var[c]
        return mean, var


def _best(models, history: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per lead and channel the prediction of the model (or of the mean) with the lowest
    final prediction error: (mean, variance), each (leads + 1) × 2."""
    signal_mean, signal_var = models[0].mean()
    weight = models[0].moment_weight
    best_var = np.broadcast_to(signal_var * fpe_factor(weight, 1), (models[0].leads + 1, 2))
    best_mean = np.broadcast_to(signal_mean, best_var.shape).copy()
    best_var = best_var.copy()
    for model in models:
        mean, var = model.predict(history)
        better = model.valid[:, None] & (var < best_var)
        best_mean[better], best_var[better] = mean[better], var[better]
    return best_mean, best_var
