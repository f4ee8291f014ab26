"""Wind on the UAV: a mean wind plus MIL-F-8785C low-altitude Dryden turbulence.

With h the altitude in feet (clamped to [10, 1000] ft, the model's range):
L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2, σ_w = 0.1 W₂₀,
σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4, and the shaping filters
H_u(s) = σ_u √(2L_u/(πV)) / (1 + (L_u/V) s),
H_v(s) = σ_v √(L_v/(πV)) (1 + √3 (L_v/V) s) / (1 + (L_v/V) s)² (H_w alike with L_w, σ_w),
whose outputs have variance σ² for every V. u is along the mean wind, v across it, w up.

Each channel is discretized exactly at the sample period (the step noise's covariance is the
stationary covariance minus its propagated self), so the realized standard deviation does not
depend on the step; states are kept whitened so that a changing altitude or speed (a new L/V)
keeps the stationary variance. ``auto`` takes W₂₀ as the mean wind's
speed; the named levels set W₂₀ = 15/30/45 kt for the intensities only.
"""

from __future__ import annotations

import functools

import numpy as np

from ..config.world import KNOT_MPS, WindParams, w20_mps  # noqa: F401  (re-exported)

FOOT_M = 0.3048


def dryden_scales(altitude_m: float, w20: float) -> tuple[np.ndarray, np.ndarray]:
    """([σ_u, σ_v, σ_w] (m/s), [L_u, L_v, L_w] (m)) at ``altitude_m`` for W₂₀ = ``w20`` m/s."""
    h = float(np.clip(altitude_m / FOOT_M, 10.0, 1000.0))
    base = 0.177 + 0.000823 * h
    length_u = h / base**1.2 * FOOT_M
    sigma_w = 0.1 * w20
    sigma_u = sigma_w / base**0.4
    return np.array([sigma_u, sigma_u, sigma_w]), np.array([length_u, length_u, h * FOOT_M])


@functools.lru_cache(maxsize=64)
def transverse_step(tau: float, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact step of (1 + √3 τ s)/(1 + τ s)² driven by unit white noise, in whitened state.

    For ẋ = [[0, 1], [−1/τ², −2/τ]] x + [0, 1/τ²] ξ with output y = x₁ + √3 τ x₂ the
    stationary covariance is P = diag(1/(4τ), 1/(4τ³)) and Var y = 1/τ. In s = P^{-1/2} x
    (identity covariance whatever τ is) the step is s⁺ = M s + L n with M = P^{-1/2} Φ P^{1/2},
    L Lᵀ = I − M Mᵀ (exact: P = Φ P Φᵀ + Q_d), and the unit-variance output is c·s.
    """
    r = dt / tau
    phi = np.exp(-r) * np.array([[1 + r, dt], [-r / tau, 1 - r]])
    root = np.array([0.5 / np.sqrt(tau), 0.5 / np.sqrt(tau**3)])  # √diag(P)
    m = phi * root[None, :] / root[:, None]
    noise = np.linalg.cholesky(np.eye(2) - m @ m.T + 1e-15 * np.eye(2))
    out = np.sqrt(tau) * np.array([1.0, np.sqrt(3.0) * tau]) * root
    for array in (m, noise, out):  # shared by the cache
        array.flags.writeable = False
    return m, noise, out


class DrydenChannel:
    """One transverse (v, w) channel with unit stationary output variance."""

    def __init__(self, rng: np.random.Generator):
        self.rng = rng
        self.s = rng.standard_normal(2)  # starts in the stationary distribution

    def step(self, tau: float, dt: float) -> float:
        m, noise, out = transverse_step(tau, dt)
        self.s = m @ self.s + noise @ self.rng.standard_normal(2)
        return float(out @ self.s)


class Wind:
    """v_wind(t) (m/s, world frame, 3-D) seen by the UAV, one draw per sample period."""

    def __init__(self, params: WindParams, rng: np.random.Generator, sample_time: float):
        self.params, self.rng, self.dt = params, rng, sample_time
        self.mean = np.array([*params.mean_mps, 0.0])
        self.w20 = w20_mps(params)
        speed = np.hypot(*params.mean_mps)
        direction = np.array(params.mean_mps) / speed if speed > 0 else np.array([1.0, 0.0])
        self._along, self._across = direction, np.array([-direction[1], direction[0]])
        self._u: float | None = None
        self._v, self._w = DrydenChannel(rng), DrydenChannel(rng)
        self.gust = np.zeros(3)
        """The last turbulence sample [u, v, w] (m/s) in the mean wind's axes."""

    @property
    def turbulent(self) -> bool:
        return self.params.turbulence != "none" and self.w20 > 0

    def advection_speed(self, uav_velocity: np.ndarray) -> float:
        """V: max(mean wind, airspeed, floor) (m/s)."""
        airspeed = float(np.linalg.norm(np.asarray(uav_velocity) - self.mean))
        return max(float(np.linalg.norm(self.mean)), airspeed, self.params.min_advection_mps)

    def sample(self, altitude_m: float, uav_velocity: np.ndarray) -> np.ndarray:
        """The wind velocity over the next sample period at the UAV's altitude and speed."""
        if not self.turbulent:
            return self.mean.copy()
        sigma, length = dryden_scales(altitude_m, self.w20)
        speed = self.advection_speed(uav_velocity)
        if self._u is None:
            self._u = self.rng.standard_normal()
        else:
            a = np.exp(-speed * self.dt / length[0])
            self._u = a * self._u + np.sqrt(1 - a * a) * self.rng.standard_normal()
        v = self._v.step(length[1] / speed, self.dt)
        w = self._w.step(length[2] / speed, self.dt)
        self.gust = sigma * np.array([self._u, v, w])
        horizontal = self.gust[0] * self._along + self.gust[1] * self._across
        return self.mean + np.array([*horizontal, self.gust[2]])
