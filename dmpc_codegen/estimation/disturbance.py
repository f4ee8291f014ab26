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
"""

from __future__ import annotations

from dataclasses import dataclass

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


def observer_model(model: LinearModel, disturbance_sigma: float) -> ObserverModel:
    """Φ, Γ, Q, R of the augmented model and its steady-state gain."""
    nx, E = model.nx, disturbance_matrix(model)
    nd, t = E.shape[1], model.sample_time
    phi = np.block([[model.A, E], [np.zeros((nd, nx)), np.eye(nd)]])
    gamma = np.vstack([model.B, np.zeros((nd, model.nu))])
    q = np.zeros((nx + nd, nx + nd))
    q[:nx, :nx] = MODEL_SIGMA_MPS2**2 * E @ E.T / t  # white acceleration through E over T_s
    q[nx:, nx:] = disturbance_sigma**2 * t * np.eye(nd)
    r = MEASUREMENT_SIGMA**2 * np.eye(nx)
    c = np.hstack([np.eye(nx), np.zeros((nx, nd))])
    predicted = scipy.linalg.solve_discrete_are(phi.T, c.T, q, r)
    gain = predicted @ c.T @ np.linalg.inv(c @ predicted @ c.T + r)
    corrected = (np.eye(nx + nd) - gain @ c) @ predicted
    return ObserverModel(phi, gamma, gain, (corrected + corrected.T) / 2, nx)


class DisturbanceObserver:
    """d̂ of one controller model ('h', 'b' or 'v') from measured states and applied inputs."""

    def __init__(self, model: LinearModel, disturbance_sigma: float,
                 initial: np.ndarray | None = None):
        """``initial``: x̂ to start from; None starts from the first measured state."""
        self.model = observer_model(model, disturbance_sigma)
        nd = len(VELOCITY_STATES[model.name])
        self.xi = np.zeros(model.nx + nd)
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
        m = self.model
        if not self._started:
            self.xi[:m.nx], self._started = measured, True
        if self._applied is not None:
            self.xi = m.phi @ self.xi + m.gamma @ self._applied
            self._applied = None
        innovation = np.asarray(measured, float) - self.xi[:m.nx]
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
