"""Spectral lines of a window of samples: a comb of lines over the periodogram's band.

Why the periodogram, and why a comb rather than its peaks: a deck in a sea is a *continuous*
spectrum (JONSWAP realized as 50–200 sinusoids whose frequencies a 30–60 s window cannot
resolve), not a few lines. What the Kalman filter needs is a model whose spectrum matches the
deck's, because the filter is then the optimal linear predictor; the periodogram estimates
that spectrum directly, in O(n log n), with no iteration and no failure mode (in C a fixed-size
power-of-two FFT). Its peaks do not: with a Hann window, peaks closer than two resolution bins
merge, so a 60 s window of a sea-state-4 deck shows 4–6 of them, and a bank of 4–6 lines, each
as wide as its share of the spectrum, forgets the phase within seconds (measured, sea state 4: vertical-speed
RMS error 2 s ahead 0.27 m/s against 0.20 for the comb of 32 lines, and 0.14 for the optimal
linear predictor that knows the true spectrum). ESPRIT assumes a few lines in white noise (its model
order is the number of lines, which a continuous spectrum does not have), and an AR fit's roots
of a broadband process wander with the order and the noise.

Sharper is not better here. Tried and measured on the same sea-state-4 run (2 s ahead,
vertical speed): Burg AR spectrum quantized into the same comb 0.200 m/s (no gain, one more
failure mode); the periodogram deconvolved by spectral CLEAN then quantized 0.235; CLEAN's lines
alone 0.236. Deconvolution fits this window's realization of an unresolvable spectrum; the
window-smoothed periodogram is the better estimate of the spectrum the next seconds share. The
price is paid on pure tones: a tone's Hann lobe (±2 resolutions) spreads over several lines, so
a known three-tone deck is predicted 2 s ahead to ≈ 0.08 m, where CLEAN's sharp lines got
≈ 0.01–0.02 m in a 30 s-window trial (tests/test_deck_prediction.py states the bound).

Method: Hann window, zero-padded to 4× the window, one-sided PSD in units²·s/rad with the
known white measurement-noise floor subtracted (for the pad height, above σ_ż/σ_z rad/s the
vertical speed's PSD / ω² — sea state 1's short waves sit near the height's noise: 2 s ahead
its vertical-speed error fell from 0.081 to 0.037 m/s, the naive one being 0.069); the band is where the remaining PSD holds all
but ``TAIL`` of the energy (and lies above one resolution 2π/T_w and 30 dB below the peak);
it is cut into ``count`` equal cells. Each cell is one line at the cell's PSD centroid (the
interpolated frequency), carrying the cell's integrated PSD as its variance P_i, with half-width
ζ_i = δ/4 (δ the cell width): narrow enough that the comb's Lorentzians do not smear the
spectrum, so the model keeps the phase for about 4/δ seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PAD = 4
"""Zero padding factor of the FFT."""
RELATIVE_FLOOR = 1e-3
"""PSD 30 dB below the strongest bin is noise that survived the floor subtraction (the
periodogram of white noise is χ²₂-distributed about its mean), not sea."""
TAIL = 1e-3
"""Energy left outside the band, half on each side."""
WIDTH_PER_CELL = 0.25
"""A line's half-width ζ_i in cell widths δ."""


@dataclass(frozen=True)
class Lines:
    """``count`` spectral lines; unused ones have power 0 (an oscillator that stays at 0)."""

    omega: np.ndarray
    """ω_i (rad/s)."""
    power: np.ndarray
    """P_i: the variance the line carries (units²)."""
    width: np.ndarray
    """ζ_i (rad/s): half-width of the line (the oscillator's damping)."""


def periodogram(x: np.ndarray, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """(ω (rad/s), one-sided PSD (units²·s/rad)) of the Hann-windowed, zero-padded x − mean;
    Σ PSD·Δω ≈ var(x)."""
    n = x.size
    window = np.hanning(n + 2)[1:-1]
    nfft = 1 << int(np.ceil(np.log2(PAD * n)))
    spectrum = np.fft.rfft((x - x.mean()) * window, nfft)
    psd = 2.0 * np.abs(spectrum) ** 2 / (rate_hz * np.sum(window**2)) / (2 * np.pi)
    psd[0] /= 2.0
    return 2 * np.pi * np.fft.rfftfreq(nfft, 1.0 / rate_hz), psd


def _band(omega: np.ndarray, signal: np.ndarray) -> tuple[float, float]:
    cumulative = np.cumsum(signal) / np.sum(signal)
    low = omega[np.searchsorted(cumulative, TAIL / 2)]
    high = omega[min(np.searchsorted(cumulative, 1 - TAIL / 2), omega.size - 1)]
    return float(low), float(max(high, low + (omega[1] - omega[0])))


def signal_psd(x: np.ndarray, rate_hz: float, noise_var: float,
               rate: np.ndarray | None = None, rate_noise_var: float = 0.0
               ) -> tuple[np.ndarray, np.ndarray]:
    """(ω, PSD of the signal) of samples ``x`` with white noise of variance ``noise_var``, the
    floor subtracted. With the samples of its rate ẋ (noise ``rate_noise_var``), above
    ω = σ_ẋ/σ_x — where the rate's floor divided by ω² is the lower one — the PSD is the
    rate's divided by ω²: at the short waves of low sea states the rate sees the deck better."""
    omega, psd = periodogram(np.asarray(x, dtype=float), rate_hz)
    signal = np.maximum(psd - noise_var / (np.pi * rate_hz), 0.0)
    if rate is not None:
        _, rate_psd = periodogram(np.asarray(rate, dtype=float), rate_hz)
        from_rate = np.maximum(rate_psd - rate_noise_var / (np.pi * rate_hz), 0.0)
        above = omega**2 * noise_var > rate_noise_var
        signal[above] = from_rate[above] / omega[above] ** 2
    signal[omega < 2 * np.pi * rate_hz / x.size] = 0.0
    return omega, signal


def identify_lines(x: np.ndarray, rate_hz: float, count: int, noise_var: float,
                   min_width: float = 0.0, rate: np.ndarray | None = None,
                   rate_noise_var: float = 0.0) -> Lines:
    """``count`` lines of samples ``x`` taken at ``rate_hz`` with white noise of variance
    ``noise_var`` (and optionally of its rate, :func:`signal_psd`); an empty cell (or a short
    or flat window) leaves a power-0 line."""
    omega_out, power = np.zeros(count), np.zeros(count)
    width = np.full(count, max(min_width, 1e-6))
    if x.size < 16:
        return Lines(omega_out, power, width)
    omega, signal = signal_psd(x, rate_hz, noise_var, rate, rate_noise_var)
    if signal.max() <= 0:
        return Lines(omega_out, power, width)
    signal[signal < RELATIVE_FLOOR * signal.max()] = 0.0
    low, high = _band(omega, signal)
    delta = (high - low) / count
    cell_of = np.floor((omega - low) / delta).astype(int)
    step = omega[1] - omega[0]
    for j in range(count):
        cell = (cell_of == j) & (signal > 0)
        mass = float(np.sum(signal[cell]))
        if mass > 0:
            omega_out[j] = float(np.sum(signal[cell] * omega[cell])) / mass
            power[j] = mass * step
    width[:] = max(WIDTH_PER_CELL * delta, min_width)
    return Lines(omega_out, power, width)

