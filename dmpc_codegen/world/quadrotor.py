"""The quadrotor the paper's controller abstracts: 3-D translation, attitude and thrust loops.

State x = [p_x, p_y, z, v_x, v_y, w, φ, θ, a_T] (world frame, z up; R = R_y(θ) R_x(φ), yaw 0):

    φ̇ = (k_φ φ_cmd − φ)/τ_φ,   θ̇ = (k_θ θ_cmd − θ)/τ_θ,   |φ_cmd|, |θ_cmd| ≤ tilt_max
    a_T,cmd = (g + (k_w w_cmd − w)/τ_w) / (cos φ cos θ)  saturated to [0, a_T,max]
    ȧ_T = (a_T,cmd − a_T)/τ_T                            (motor lag; τ_T = 0: a_T = a_T,cmd)
    v̇ = a_T [sin θ cos φ, −sin φ, cos θ cos φ] − g e_z − K_lin v_r − c_q ‖v_r‖ v_r,
    v_r = v − v_wind.

A time constant of 0 makes that loop ideal (algebraic). The agents' commands (a*, w_cmd) become
the attitude set-points through the paper's map (models.attitude_commands), evaluated at each
sample with the vehicle's own vertical speed and held over the sample period; the vertical-speed
loop runs continuously inside the vehicle. One CasADi Function call integrates a whole sample
period with fixed-step RK4 (unrolled), so a step costs one call.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..config import Config
from ..errors import ConfigError
from ..models import GRAVITY, attitude_commands
from ..config.world import MAX_SUBSTEPS, QuadrotorParams

STATE_NAMES = ("p_x", "p_y", "z", "v_x", "v_y", "w", "phi", "theta", "a_T")


def _first_order(state, target, tau: float):
    """(value used, derivative): the loop's state, or the target itself when τ = 0."""
    if tau == 0.0:
        return target, ca.SX(0)
    return state, (target - state) / tau


def quadrotor_rhs(params: QuadrotorParams, tau_w: float, k_w: float) -> ca.Function:
    """ẋ = f(x, u, v_wind) with u = [φ_cmd, θ_cmd, w_cmd] (set-points already limited)."""
    x, u, wind = ca.SX.sym("x", 9), ca.SX.sym("u", 3), ca.SX.sym("v_wind", 3)
    vel = x[3:6]
    phi, dphi = _first_order(x[6], params.k_roll * u[0], params.tau_roll_s)
    theta, dtheta = _first_order(x[7], params.k_pitch * u[1], params.tau_pitch_s)
    thrust_cmd = (GRAVITY + (k_w * u[2] - vel[2]) / tau_w) / (ca.cos(phi) * ca.cos(theta))
    thrust_cmd = ca.fmax(thrust_cmd, 0.0)
    if params.thrust_max_mps2 is not None:
        thrust_cmd = ca.fmin(thrust_cmd, params.thrust_max_mps2)
    thrust, dthrust = _first_order(x[8], thrust_cmd, params.motor_lag_s)
    direction = ca.vertcat(ca.sin(theta) * ca.cos(phi), -ca.sin(phi),
                           ca.cos(theta) * ca.cos(phi))
    v_rel = vel - wind
    drag = ca.diag(ca.DM(params.linear_drag)) @ v_rel
    drag += params.quadratic_drag * ca.norm_2(v_rel) * v_rel
    accel = thrust * direction - ca.vertcat(0, 0, GRAVITY) - drag
    xdot = ca.vertcat(vel, accel, dphi, dtheta, dthrust)
    return ca.Function("quadrotor_rhs", [x, u, wind], [xdot], ["x", "u", "v_wind"], ["xdot"])


def rk4_step(rhs: ca.Function, sample_time: float, substep: float) -> ca.Function:
    """x(t + T_s) from x(t) by ``T_s / substep`` RK4 steps, inputs held (one Function)."""
    steps = sample_time / substep
    if steps > MAX_SUBSTEPS * (1 + 1e-9):
        raise ConfigError(f"world.uav.integration_step_s: must be at least sample_time/"
                          f"{MAX_SUBSTEPS} = {sample_time / MAX_SUBSTEPS:g} s, got {substep}")
    steps = int(round(steps))
    if steps < 1 or abs(steps * substep - sample_time) > 1e-9:
        raise ConfigError(f"world.uav.integration_step_s: sample_time ({sample_time}) must be "
                          f"a whole number of integration steps, got {substep}")
    x0, u, wind = ca.SX.sym("x", 9), ca.SX.sym("u", 3), ca.SX.sym("v_wind", 3)
    h, x = sample_time / steps, x0
    for _ in range(steps):
        k1 = rhs(x, u, wind)
        k2 = rhs(x + h / 2 * k1, u, wind)
        k3 = rhs(x + h / 2 * k2, u, wind)
        k4 = rhs(x + h * k3, u, wind)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("quadrotor_step", [x0, u, wind], [x], ["x", "u", "v_wind"], ["x_next"])


class QuadrotorPlant:
    """The UAV as a quadrotor; ``step(command, wind)`` advances one sample period T_s."""

    def __init__(self, config: Config, params: QuadrotorParams, position, velocity):
        vertical = config.uav.vertical
        self.params, self.vertical = params, vertical
        self._rhs = quadrotor_rhs(params, vertical.tau_w, vertical.k_w)
        self._step = rk4_step(self._rhs, config.sample_time, params.integration_step_s)
        # Called through a buffer on fixed arrays: a plain call converts every argument to
        # and from DM (≈ 3/4 of its cost at one T_s).
        self._inputs = (np.zeros(9), np.zeros(3), np.zeros(3))
        self._next = np.zeros(9)
        buffer, self._evaluate = self._step.buffer()
        for i, array in enumerate(self._inputs):
            buffer.set_arg(i, memoryview(array))
        buffer.set_res(0, memoryview(self._next))
        self._buffer = buffer  # keeps the buffer (and its views) alive
        self.x = np.concatenate([position, velocity, [0.0, 0.0, GRAVITY]]).astype(float)
        self.setpoint = np.zeros(3)
        """[φ_cmd, θ_cmd, w_cmd] applied over the last step (after the tilt limit)."""

    def attitude_setpoints(self, command: np.ndarray) -> np.ndarray:
        """[φ_cmd, θ_cmd, w_cmd] from [a_x, a_y, w_cmd] by the paper's map, tilt-limited."""
        roll, pitch = attitude_commands(command[:2], command[2], self.x[5], self.vertical)
        limit = self.params.tilt_max_rad
        if limit is not None:
            roll, pitch = np.clip([roll, pitch], -limit, limit)
        return np.array([roll, pitch, command[2]], dtype=float)

    def step(self, command: np.ndarray, wind: np.ndarray | None = None) -> np.ndarray:
        wind = np.zeros(3) if wind is None else wind
        self.setpoint = self.attitude_setpoints(np.asarray(command, dtype=float))
        for array, value in zip(self._inputs, (self.x, self.setpoint, wind)):
            array[:] = value
        self._evaluate()
        x = self._next.copy()
        p = self.params
        # An ideal loop has no state of its own: record the value it took.
        if p.tau_roll_s == 0.0:
            x[6] = p.k_roll * self.setpoint[0]
        if p.tau_pitch_s == 0.0:
            x[7] = p.k_pitch * self.setpoint[1]
        if p.motor_lag_s == 0.0:
            x[8] = float(self._thrust_command(x))
        self.x = x
        return x

    def _thrust_command(self, x: np.ndarray) -> float:
        w_cmd, (phi, theta) = self.setpoint[2], x[6:8]
        value = (GRAVITY + (self.vertical.k_w * w_cmd - x[5]) / self.vertical.tau_w)
        value = max(value / (np.cos(phi) * np.cos(theta)), 0.0)
        limit = self.params.thrust_max_mps2
        return value if limit is None else min(value, limit)

    @property
    def position(self) -> np.ndarray:
        return self.x[0:3].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.x[3:6].copy()

    @property
    def tilt(self) -> float:
        """Angle (rad) between the thrust axis and the vertical."""
        return float(np.arccos(np.cos(self.x[6]) * np.cos(self.x[7])))
