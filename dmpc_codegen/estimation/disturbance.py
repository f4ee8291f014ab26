"""The offset-free disturbance observer: a Kalman filter on the controller's model augmented
with a constant (random-walk) acceleration disturbance per velocity state.

    ξ = [x; d],   ξ[k+1] = [[A, E], [0, I]] ξ[k] + [B; 0] u[k] + w,   y[k] = x[k] + v

(Pannocchia & Rawlings 2003; Maeder, Borrelli & Morari 2009). y is the state the agent's
vehicle reports (a fix, the world's Kalman estimate or an autopilot's), u the command that was
really applied over the previous step, so it runs the same in simulation and deployed. With
the full state measured, (Φ, C) is detectable whenever E has full column rank, so the filter
converges and a constant disturbance is estimated without offset. The gain is the
steady-state one (discrete Riccati equation, solved once): a fixed linear recursion with no
allocation per step, as a C implementation would run it.

With an actuator lag τ_a (the vehicle realizes its commanded input through a first-order
loop, as the quadrotor's attitude loop realizes a*), ξ gains the realized input a:
ȧ = (u − a)/τ_a, and x is driven by a instead of u. Without it, the lag is read as
disturbance: a command step of Δu shows as a disturbance of −Δu that decays over τ_a, and the
estimate moves against every change of the command.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg

from ..models import LinearModel, VELOCITY_STATES, disturbance_matrix

MODEL_SIGMA_MPS2 = 0.5
"""σ (m/s²) of the white acceleration the observer allows for what the linear model misses
(the quadrotor's attitude loop, drag nonlinearity): without it every modelling error would be
read as disturbance at once."""
MEASUREMENT_SIGMA = 0.05
"""σ of the measured state the observer assumes: 5 cm and 5 cm/s (an RTK-class fix, or the
world's filtered estimate)."""


@dataclass(frozen=True)
class ObserverModel:
    """The augmented model and its steady-state Kalman gain."""

    phi: np.ndarray
    gamma: np.ndarray
    gain: np.ndarray
    """L (n_x + n_d × n_x): ξ̂ ← ξ̂⁻ + L (y − x̂⁻)."""
    covariance: np.ndarray
    """Steady-state P of ξ after a correction."""
    nx: int
    """States before d in ξ: the model's, and the realized inputs with an actuator lag."""


def _lagged(model: LinearModel, lag_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Φ, Γ, E of [x; a] with ȧ = (u − a)/τ_a, x driven by a (exact ZOH)."""
    nx, nu = model.nx, model.nu
    x, u = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
    rhs = model.ode(x, u)
    a_c, b_c = (np.array(ca.Function("ode_jacobian", [x, u], [ca.jacobian(rhs, v)])(
        np.zeros(nx), np.zeros(nu))) for v in (x, u))
    n, nd = nx + nu, len(VELOCITY_STATES[model.name])
    block = np.zeros((n + nd + nu,) * 2)
    block[:nx, :nx], block[:nx, nx:n] = a_c, b_c
    block[nx:n, nx:n] = -np.eye(nu) / lag_s
    block[list(VELOCITY_STATES[model.name]), n + np.arange(nd)] = 1.0
    block[nx:n, n + nd:] = np.eye(nu) / lag_s
    phi = scipy.linalg.expm(block * model.sample_time)
    return phi[:n, :n], phi[:n, n + nd:], phi[:n, n:n + nd]


def observer_model(model: LinearModel, disturbance_sigma: float,
                   actuator_lag_s: float | None = None) -> ObserverModel:
    """Φ, Γ, Q, R of the augmented model and its steady-state gain."""
    if actuator_lag_s is None:
        A, B, E = model.A, model.B, disturbance_matrix(model)
    else:
        A, B, E = _lagged(model, actuator_lag_s)
    nx, m, nd, t = A.shape[0], model.nx, E.shape[1], model.sample_time
    phi = np.block([[A, E], [np.zeros((nd, nx)), np.eye(nd)]])
    gamma = np.vstack([B, np.zeros((nd, model.nu))])
    q = np.zeros((nx + nd, nx + nd))
    q[:nx, :nx] = MODEL_SIGMA_MPS2**2 * E @ E.T / t  # white acceleration through E over T_s
    q[nx:, nx:] = disturbance_sigma**2 * t * np.eye(nd)
    r = MEASUREMENT_SIGMA**2 * np.eye(m)
    c = np.hstack([np.eye(m), np.zeros((m, nx - m + nd))])
    predicted = scipy.linalg.solve_discrete_are(phi.T, c.T, q, r)
    gain = predicted @ c.T @ np.linalg.inv(c @ predicted @ c.T + r)
    corrected = (np.eye(nx + nd) - gain @ c) @ predicted
    return ObserverModel(phi, gamma, gain, (corrected + corrected.T) / 2, nx)


class DisturbanceObserver:
    """d̂ of one controller model ('h', 'b' or 'v') from measured states and applied inputs."""

    def __init__(self, model: LinearModel, disturbance_sigma: float,
                 initial: np.ndarray | None = None, actuator_lag_s: float | None = None):
        """``initial``: x̂ to start from; None starts from the first measured state.
        ``actuator_lag_s``: τ_a of the realized input (None: realized at once)."""
        self.model = observer_model(model, disturbance_sigma, actuator_lag_s)
        self.measured_states = model.nx
        nd = len(VELOCITY_STATES[model.name])
        self.xi = np.zeros(self.model.nx + nd)
        self._started = initial is not None
        if initial is not None:
            self.xi[:model.nx] = initial
        self._applied: np.ndarray | None = None

    @property
    def disturbance(self) -> np.ndarray:
        """d̂ (m/s²), one per velocity state."""
        return self.xi[self.model.nx:].copy()

    def update(self, measured: np.ndarray) -> np.ndarray:
        """Correct with this step's measured state (after predicting with the last applied
        command, if any) and return d̂."""
        m, n = self.model, self.measured_states
        if not self._started:
            self.xi[:n], self._started = measured, True
        if self._applied is not None:
            self.xi = m.phi @ self.xi + m.gamma @ self._applied
            self._applied = None
        innovation = np.asarray(measured, float) - self.xi[:n]
        self.xi = self.xi + m.gain @ innovation
        return self.disturbance

    def applied(self, command: np.ndarray) -> None:
        """The command the vehicle really applied over this step (the hold, when it held)."""
        self._applied = np.asarray(command, float).copy()

    def predict(self, command: np.ndarray) -> None:
        """A step with no measurement (a state that never arrived): predict only."""
        self.applied(command)
        self.xi = self.model.phi @ self.xi + self.model.gamma @ self._applied
        self._applied = None
