"""Vehicle models: CasADi continuous-time ODEs, discretized exactly (zero-order hold) at T_s.

x_h = [p_x, p_y, u, v], u_h = a*  (UAV horizontal):  ṗ = v,  v̇ = −k_d v + a*
x_v = [h, w],           u_v = w_cmd (UAV vertical):  ḣ = w,  ẇ = (k_w w_cmd − w)/τ_w
x_b = [p_x, p_y, v_x, v_y], u_b = a (USV):           ṗ = v,  v̇ = −k_d v + a
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg

from .config import Config, VerticalParams
from .config.world import GRAVITY  # g (m/s²), used here and re-exported


@dataclass(frozen=True)
class LinearModel:
    """A discrete-time linear model x[k+1] = A x[k] + B u[k] obtained from a CasADi ODE."""

    name: str
    """Short name: 'h' (UAV horizontal), 'v' (UAV vertical) or 'b' (USV)."""
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    ode: ca.Function
    """Continuous-time right-hand side ẋ = f(x, u)."""
    A: np.ndarray
    B: np.ndarray
    sample_time: float

    @property
    def nx(self) -> int:
        return len(self.state_names)

    @property
    def nu(self) -> int:
        return len(self.input_names)

    def step(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """One sample period of the discretized model."""
        return self.A @ x + self.B @ u


def discretize_zoh(ode: ca.Function, nx: int, nu: int, sample_time: float):
    """Exact ZOH of a linear ODE: expm([[A_c, B_c], [0, 0]]·T_s) = [[A, B], [0, I]]."""
    x, u = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
    rhs = ode(x, u)
    jac = ca.Function("ode_jacobians", [x, u], [ca.jacobian(rhs, x), ca.jacobian(rhs, u)])
    a_c, b_c = (np.array(m) for m in jac(np.zeros(nx), np.zeros(nu)))
    block = np.zeros((nx + nu, nx + nu))
    block[:nx, :nx], block[:nx, nx:] = a_c, b_c
    phi = scipy.linalg.expm(block * sample_time)
    return phi[:nx, :nx], phi[:nx, nx:]


def _build(name, state_names, input_names, rhs_of, sample_time) -> LinearModel:
    x = ca.SX.sym("x", len(state_names))
    u = ca.SX.sym("u", len(input_names))
    ode = ca.Function(f"ode_{name}", [x, u], [rhs_of(x, u)], ["x", "u"], ["xdot"])
    A, B = discretize_zoh(ode, len(state_names), len(input_names), sample_time)
    return LinearModel(name, tuple(state_names), tuple(input_names), ode, A, B, sample_time)


def _planar_rhs(drag):
    def rhs(x, u):
        return ca.vertcat(x[2], x[3], -drag[0] * x[2] + u[0], -drag[1] * x[3] + u[1])
    return rhs


def uav_horizontal(config: Config) -> LinearModel:
    """f_h: UAV horizontal motion with drag k_dx, k_dy and acceleration input a*."""
    return _build("h", ("p_x", "p_y", "u", "v"), ("a_x", "a_y"),
                  _planar_rhs(config.uav.drag), config.sample_time)


def usv(config: Config) -> LinearModel:
    """f_b: USV horizontal motion with drag and acceleration input a."""
    return _build("b", ("p_x", "p_y", "v_x", "v_y"), ("a_x", "a_y"),
                  _planar_rhs(config.usv.drag), config.sample_time)


def uav_vertical(config: Config) -> LinearModel:
    """f_v: UAV height h above the deck and vertical speed w, first-order response to w_cmd."""
    tau, k_w = config.uav.vertical.tau_w, config.uav.vertical.k_w

    def rhs(x, u):
        return ca.vertcat(x[1], (k_w * u[0] - x[1]) / tau)

    return _build("v", ("h", "w"), ("w_cmd",), rhs, config.sample_time)


def model_for(name: str, config: Config) -> LinearModel:
    """The model of subsystem σ ∈ {'h', 'b', 'v'}."""
    return {"h": uav_horizontal, "b": usv, "v": uav_vertical}[name](config)


def attitude_commands(a: np.ndarray, w_cmd: float, w: float, vertical: VerticalParams):
    """(φ_cmd, θ_cmd): θ = atan(a_x / (g + (k_w w_cmd − w)/τ_w)), φ = atan(−a_y / (…)).

    The paper's map (Sect. 2.1) from the horizontal accelerations a* and the vertical speed
    command to the attitude set-points of the vehicle's loops.
    """
    thrust = GRAVITY + (vertical.k_w * w_cmd - w) / vertical.tau_w
    return float(np.arctan(-a[1] / thrust)), float(np.arctan(a[0] / thrust))


VELOCITY_STATES = {"h": (2, 3), "b": (2, 3), "v": (1,)}
"""Indices of the velocity states of each model: where an acceleration disturbance enters."""


def disturbance_matrix(model: LinearModel) -> np.ndarray:
    """E (n_x × n_d): x[k+1] = A x[k] + B u[k] + E d for a constant acceleration d (m/s²)
    on each velocity state over the step (exact ZOH, like A and B)."""
    nx, velocities = model.nx, VELOCITY_STATES[model.name]
    x, u = ca.SX.sym("x", nx), ca.SX.sym("u", model.nu)
    a_c = np.array(ca.Function("a_c", [x, u], [ca.jacobian(model.ode(x, u), x)])(
        np.zeros(nx), np.zeros(model.nu)))
    e_c = np.zeros((nx, len(velocities)))
    e_c[list(velocities), range(len(velocities))] = 1.0
    block = np.zeros((nx + e_c.shape[1],) * 2)
    block[:nx, :nx], block[:nx, nx:] = a_c, e_c
    return scipy.linalg.expm(block * model.sample_time)[:nx, nx:]
