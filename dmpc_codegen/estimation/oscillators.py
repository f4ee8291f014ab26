"""A steady-state Kalman filter over a bank of damped harmonic oscillators (one DOF).

State x = [b, c_1, s_1, …, c_M, s_M]: a mean b (random walk, σ_b²·τ per τ) and M phasors, each
a stochastic resonator ẋ_i = (−ζ_i I + ω_i J) x_i + w_i with isotropic white w_i, J the 90°
rotation. Its exact discretization over any τ is x_i ← e^{−ζ_i τ} R(ω_i τ) x_i with process
noise P_i (1 − e^{−2ζ_i τ}) I, stationary variance P_i and a Lorentzian line of half-width ζ_i
at ω_i: the spectrum identified from the window (:mod:`.spectrum`) is the filter's model. The
signal is y = b + Σ c_i and its rate ẏ = Σ (−ζ_i c_i − ω_i s_i).

The samples come at a fixed period, so the filter runs at its steady-state gain (the discrete
algebraic Riccati equation, solved once per identification): the per-sample update is two
fixed-size matrix–vector products into preallocated buffers — no allocation, no inverse, the
same loop in C — and the posterior covariance P⁺ is constant between identifications.
Forecasts propagate the posterior exactly to arbitrary lead times (the latency, then k·dt).
"""

from __future__ import annotations

import numpy as np

from .spectrum import Lines

MIN_VARIANCE = 1e-12
"""Floor of the measurement and bias variances (a perfect sensor keeps the DARE solvable)."""


DOUBLING_TOLERANCE = 1e-12
DOUBLING_ITERATIONS = 60


def steady_state_prior(F: np.ndarray, H: np.ndarray, Q: np.ndarray, R: np.ndarray
                       ) -> np.ndarray:
    """The prior covariance P⁻ = F P⁻ Fᵀ − F P⁻ Hᵀ (H P⁻ Hᵀ + R)⁻¹ H P⁻ Fᵀ + Q of the
    steady-state filter, by the structure-preserving doubling algorithm (Chu et al. 2004):
    each iteration squares the closed loop, so lines with memories of minutes converge in
    ~15 iterations of n×n products — about 100× faster here than a QZ-based DARE solver."""
    return run_to_end(steady_state_prior_steps(F, H, Q, R))


def run_to_end(steps):
    """The value a sliced computation (a generator, :meth:`OscillatorCore`) returns."""
    while True:
        try:
            next(steps)
        except StopIteration as done:
            return done.value


def steady_state_prior_steps(F: np.ndarray, H: np.ndarray, Q: np.ndarray, R: np.ndarray):
    """:func:`steady_state_prior` one doubling per step (a generator returning P⁻)."""
    a, g, p = F.T.copy(), H.T @ np.linalg.solve(R, H), Q.copy()
    identity = np.eye(F.shape[0])
    for _ in range(DOUBLING_ITERATIONS):
        w = np.linalg.solve(identity + g @ p, np.hstack([a, g]))
        wa, wg = w[:, :a.shape[1]], w[:, a.shape[1]:]
        p_next = p + a.T @ p @ wa
        a, g = a @ wa, g + a @ wg @ a.T
        done = np.max(np.abs(p_next - p)) <= DOUBLING_TOLERANCE * max(np.max(np.abs(p_next)),
                                                                      1e-300)
        p = (p_next + p_next.T) / 2
        if done:
            return p
        yield
    raise ArithmeticError("deck predictor: the steady-state Riccati iteration did not "
                          f"converge in {DOUBLING_ITERATIONS} doublings")


class OscillatorBank:
    """One degree of freedom: ``rows`` measurement rows (1: y; 2: y and ẏ)."""

    def __init__(self, oscillators: int, rows: int, period_s: float, noise_sigma,
                 bias_sigma: float):
        self.m, self.n, self.period = oscillators, 1 + 2 * oscillators, period_s
        self.rows = rows
        self.R = np.diag(np.maximum(np.asarray(noise_sigma, dtype=float) ** 2, MIN_VARIANCE))
        self.bias_q = max(bias_sigma**2, MIN_VARIANCE)
        self.omega, self.power = np.zeros(oscillators), np.zeros(oscillators)
        self.width = np.ones(oscillators)
        self.F = np.eye(self.n)
        self.H = np.zeros((rows, self.n))
        self.K = np.zeros((self.n, rows))
        self.P = np.eye(self.n)
        """Posterior covariance (steady state)."""
        self.x = np.zeros(self.n)
        """The state; a view into :class:`BankStack`'s state when stacked."""

    def output_rows(self) -> np.ndarray:
        """[y row; ẏ row] of the current model (rows × n)."""
        h = np.zeros((2, self.n))
        h[0, 0], h[0, 1::2] = 1.0, 1.0
        h[1, 1::2], h[1, 2::2] = -self.width, -self.omega
        return h[:self.rows]

    def _transition(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        f, q = np.eye(self.n), np.zeros((self.n, self.n))
        q[0, 0] = self.bias_q * tau
        decay = np.exp(-self.width * tau)
        cos, sin = decay * np.cos(self.omega * tau), decay * np.sin(self.omega * tau)
        grow = self.power * (1 - np.exp(-2 * self.width * tau))
        for i in range(self.m):
            c, s = 1 + 2 * i, 2 + 2 * i
            f[c, c], f[c, s], f[s, c], f[s, s] = cos[i], -sin[i], sin[i], cos[i]
            q[c, c] = q[s, s] = grow[i]
        return f, q

    def configure(self, lines: Lines, mean: float) -> None:
        """Take the identified lines as the model: gains from the DARE; state reset to the
        mean with zero phasors (the caller replays the window)."""
        run_to_end(self.configure_steps(lines, mean))

    def configure_steps(self, lines: Lines, mean: float):
        """:meth:`configure` one Riccati doubling per step (a generator)."""
        self.omega, self.power = lines.omega.copy(), lines.power.copy()
        self.width = lines.width.copy()
        self.F, q = self._transition(self.period)
        self.H = self.output_rows()
        prior = yield from steady_state_prior_steps(self.F, self.H, q, self.R)
        s = self.H @ prior @ self.H.T + self.R
        self.K = np.linalg.solve(s, self.H @ prior).T
        posterior = (np.eye(self.n) - self.K @ self.H) @ prior
        self.P = (posterior + posterior.T) / 2
        self.x[:] = 0.0
        self.x[0] = mean

    def forecast(self, lead: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(mean, variance), each rows × len(lead), of the outputs ``lead`` seconds after the
        last sample: g_k = A(τ_k)ᵀ hᵀ, mean = g_k·x, var = g_kᵀ P⁺ g_k + h Q(τ_k) hᵀ."""
        lead = np.asarray(lead, dtype=float)
        h = self.output_rows()
        decay = np.exp(-np.outer(lead, self.width))
        cos = decay * np.cos(np.outer(lead, self.omega))
        sin = decay * np.sin(np.outer(lead, self.omega))
        grow = self.power * (1 - np.exp(-2 * np.outer(lead, self.width)))
        mean, var = np.empty((self.rows, lead.size)), np.empty((self.rows, lead.size))
        for r in range(self.rows):
            hc, hs = h[r, 1::2], h[r, 2::2]
            g = np.empty((lead.size, self.n))
            g[:, 0] = h[r, 0]
            g[:, 1::2] = cos * hc + sin * hs
            g[:, 2::2] = -sin * hc + cos * hs
            mean[r] = g @ self.x
            var[r] = (np.einsum("kn,nm,km->k", g, self.P, g) + h[r, 0] ** 2 * self.bias_q * lead
                      + grow @ (hc**2 + hs**2))
        return mean, var


class BankStack:
    """Independent banks as one block-diagonal filter: one update per sample for all of them
    (in C one fixed-size loop); each bank's state is a view into the stacked state."""

    def __init__(self, banks):
        self.banks = tuple(banks)
        n, rows = sum(b.n for b in self.banks), sum(b.rows for b in self.banks)
        self.F, self.H, self.K = np.eye(n), np.zeros((rows, n)), np.zeros((n, rows))
        self.x, self._prior, self._innovation = np.zeros(n), np.zeros(n), np.zeros(rows)
        self._blocks = []
        state, row = 0, 0
        for bank in self.banks:
            self._blocks.append((slice(state, state + bank.n), slice(row, row + bank.rows)))
            self.x[state:state + bank.n] = bank.x
            bank.x = self.x[state:state + bank.n]
            state, row = state + bank.n, row + bank.rows

    def assemble(self) -> None:
        """Copy the banks' (re)configured F, H, K into the stacked matrices."""
        for bank, (s, r) in zip(self.banks, self._blocks):
            self.F[s, s], self.H[r, s], self.K[s, r] = bank.F, bank.H, bank.K

    def predict_only(self) -> None:
        """One period without a measurement (a missed sample)."""
        np.dot(self.F, self.x, out=self._prior)
        self.x[:] = self._prior

    def update(self, z: np.ndarray) -> None:
        """One period and the sample z (all banks' rows): x ← Fx + K(z − HFx), in place."""
        np.dot(self.F, self.x, out=self._prior)
        np.dot(self.H, self._prior, out=self._innovation)
        np.subtract(z, self._innovation, out=self._innovation)
        np.dot(self.K, self._innovation, out=self.x)
        self.x += self._prior
