"""What an agent can know: noisy, delayed fixes and a Kalman filter on the controller's model.

A fix of a state vector is the true value plus Gaussian noise of per-component σ, taken every
``period`` sample periods and delivered ``latency`` periods later (the first step at or after
its arrival time: :func:`delivery_steps`). The estimate an agent gets
at step k is either the latest delivered fix (``none``) or a linear Kalman filter on the
MPC's own discretized model (``kalman``): predicted every step with the applied command,
corrected by each fix at the step it was taken, then re-propagated through the commands
applied since (exact handling of the delay).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from ..errors import ConfigError
from ..models import LinearModel


def whole_steps(value_s: float, sample_time: float, key: str) -> int:
    """``value_s`` as a whole number of sample periods (one-line error otherwise)."""
    steps = round(value_s / sample_time)
    if abs(steps * sample_time - value_s) > 1e-9:
        raise ConfigError(f"world.sensors.{key}: must be a whole number of sample periods "
                          f"({sample_time} s), got {value_s} s")
    return int(steps)


def delivery_steps(latency_s: float, sample_time: float) -> int:
    """Steps from a fix's sample to its delivery: the first step at or after its arrival
    time, ⌈latency / T_s⌉ (a latency within 1e-9 s of whole periods is that many, so whole
    latencies are exact). 0.06 s at T_s = 0.05 s: delivered 2 steps (0.1 s) after it was
    taken; a Kalman filter still corrects at the instant the fix was taken."""
    steps = round(latency_s / sample_time)
    if abs(steps * sample_time - latency_s) <= 1e-9:
        return int(steps)
    return int(math.ceil(latency_s / sample_time))


class FixSensor:
    """Fixes of one state vector: σ per component, every ``period`` steps, ``latency`` late."""

    def __init__(self, sigma, period: int, latency: int, rng: np.random.Generator):
        if period < 1:
            raise ConfigError(f"world.sensors.rate_hz: the fix period must be at least one "
                              f"sample period, got {period}")
        self.sigma = np.asarray(sigma, dtype=float)
        self.period, self.latency, self.rng = period, latency, rng
        self._pending: deque = deque()

    def observe(self, step: int, truth: np.ndarray) -> list[tuple[int, np.ndarray]]:
        """Take this step's fix (if due) and return the fixes delivered now: (taken, value)."""
        if step % self.period == 0:
            value = np.array(truth, dtype=float)
            if self.sigma.any():  # noise-free fixes are the truth itself, bit for bit
                value += self.sigma * self.rng.standard_normal(self.sigma.size)
            self._pending.append((step, value))
        delivered = []
        while self._pending and self._pending[0][0] + self.latency <= step:
            delivered.append(self._pending.popleft())
        return delivered


def white_acceleration_noise(model: LinearModel, axes, sigma: float) -> np.ndarray:
    """Q for white acceleration noise σ per axis; ``axes`` are (position, velocity) indices."""
    t = model.sample_time
    q = np.zeros((model.nx, model.nx))
    g = np.array([t * t / 2, t])
    for pos, vel in axes:
        idx = np.array([pos, vel])
        q[np.ix_(idx, idx)] += sigma**2 * np.outer(g, g)
    return q


class LatestFix:
    """``estimator: none``: the latest delivered fix, held until the next one."""

    def __init__(self, initial: np.ndarray):
        self.x = np.asarray(initial, dtype=float).copy()
        self.P = None

    def estimate(self, step: int, fixes) -> np.ndarray:
        for _, value in fixes:
            self.x = value
        return self.x.copy()

    def applied(self, step: int, command: np.ndarray) -> None:
        pass


class KalmanFilter:
    """x⁺ = A x + B u + w, w ~ N(0, Q); z = x + v, v ~ N(0, R); delayed fixes re-propagated."""

    def __init__(self, model: LinearModel, q: np.ndarray, r_sigma, initial, initial_cov,
                 max_delay_steps: int = 0, first_step: int = 0):
        self.A, self.B, self.Q = model.A, model.B, q
        self.R = np.diag(np.asarray(r_sigma, dtype=float) ** 2)
        self.x = np.asarray(initial, dtype=float).copy()
        self.P = np.asarray(initial_cov, dtype=float).copy()
        self._identity = np.eye(len(self.x))
        # A vehicle rebuilt mid-run (the log merge's USV at a logged step) starts its filter
        # at that step, not at 0.
        self.step, self._keep = first_step, max_delay_steps + 1
        self._history = {first_step: (self.x.copy(), self.P.copy())}
        """step ──► (estimate, covariance) before that step's command."""
        self._commands: dict[int, np.ndarray] = {}

    def _correct(self, x, p, z):
        gain = np.linalg.solve(p + self.R, p).T  # P (P + R)^{-1}; H = I, P, R symmetric
        x = x + gain @ (z - x)
        p = (self._identity - gain) @ p
        return x, (p + p.T) / 2

    def _predict(self, x, p, u):
        return self.A @ x + self.B @ u, self.A @ p @ self.A.T + self.Q

    def estimate(self, step: int, fixes) -> np.ndarray:
        """x̂[step] given the fixes delivered up to now (the state before step's command)."""
        if step != self.step:
            raise ValueError(f"estimate for step {step}, but commands were applied up to "
                             f"step {self.step - 1}")
        for taken, z in fixes:
            x, p = self._correct(*self._history[taken], z)
            self._history[taken] = (x, p)
            for j in range(taken, step):
                x, p = self._predict(x, p, self._commands[j])
                self._history[j + 1] = (x, p)
            self.x, self.P = x, p
        for old in [j for j in self._history if j < step - self._keep]:
            del self._history[old]
            self._commands.pop(old, None)
        return self.x.copy()

    def applied(self, step: int, command: np.ndarray) -> None:
        """Report the command applied over step ``step`` (predicts x̂[step + 1])."""
        self._commands[step] = np.asarray(command, dtype=float).copy()
        x, p = self._history[step]
        self.x, self.P = self._predict(x, p, self._commands[step])
        self.step = step + 1
        self._history[self.step] = (self.x, self.P)


class DisturbanceKalmanFilter(KalmanFilter):
    """``estimator: kalman_disturbance``: the same filter on ξ = [x; d], a random-walk
    acceleration d per velocity state (x⁺ = A x + B u + E d), so its prediction across the
    fixes' latency carries the wind or current instead of lagging behind it; z = x + v
    (H = [I 0]). The estimate is x̂ only."""

    def __init__(self, model: LinearModel, q: np.ndarray, r_sigma, initial, initial_cov,
                 disturbance: np.ndarray, disturbance_sigma: float, max_delay_steps: int = 0,
                 first_step: int = 0):
        nx, nd = model.nx, disturbance.shape[1]
        q_aug = np.zeros((nx + nd,) * 2)
        q_aug[:nx, :nx] = q
        q_aug[nx:, nx:] = disturbance_sigma**2 * model.sample_time * np.eye(nd)
        cov = np.zeros_like(q_aug)
        cov[:nx, :nx] = initial_cov
        cov[nx:, nx:] = np.eye(nd)  # (1 m/s²)²: nothing known of the disturbance at first
        super().__init__(model, q_aug, r_sigma, np.concatenate([initial, np.zeros(nd)]), cov,
                         max_delay_steps, first_step)
        self.A = np.block([[model.A, disturbance], [np.zeros((nd, nx)), np.eye(nd)]])
        self.B = np.vstack([model.B, np.zeros((nd, model.nu))])
        self.nx = nx

    def _correct(self, x, p, z):
        nx = self.nx
        gain = np.linalg.solve(p[:nx, :nx] + self.R, p[:nx, :]).T  # P Hᵀ (H P Hᵀ + R)⁻¹
        x = x + gain @ (z - x[:nx])
        p = p - gain @ p[:nx, :]
        return x, (p + p.T) / 2

    def estimate(self, step: int, fixes) -> np.ndarray:
        return super().estimate(step, fixes)[:self.nx]
