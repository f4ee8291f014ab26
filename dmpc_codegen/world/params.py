"""Parameters of the simulated world (pydantic v2): what the vehicles really do and measure.

Defaults are today's world — the controllers' own linear model, calm water, still air,
perfect and immediate state knowledge — so every existing result is a run of this world.
These models move into the config package as its ``world:`` section.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..errors import ConfigError

KNOT_MPS = 1852.0 / 3600.0
"""One knot in m/s."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True,
                              use_attribute_docstrings=True)


Pair = Annotated[list[float], Field(min_length=2, max_length=2)]
Triple = Annotated[list[float], Field(min_length=3, max_length=3)]


class QuadrotorParams(_Strict):
    """The UAV plant: `linear` (the controller's own model) or a quadrotor with attitude loops."""

    model: Literal["linear", "quadrotor"] = "linear"
    """`linear`: the discretized models the MPC predicts with; `quadrotor`: the 3-D vehicle
    whose attitude and vertical-speed loops the paper's models abstract."""
    tau_roll_s: float = Field(0.2, ge=0.0)
    """τ_φ (s): first-order roll loop time constant (0: ideal, φ = k_φ φ_cmd)."""
    tau_pitch_s: float = Field(0.2, ge=0.0)
    """τ_θ (s): first-order pitch loop time constant (0: ideal, θ = k_θ θ_cmd)."""
    k_roll: float = Field(1.0, gt=0.0)
    """k_φ: steady-state gain of the roll loop."""
    k_pitch: float = Field(1.0, gt=0.0)
    """k_θ: steady-state gain of the pitch loop."""
    tilt_max_rad: Optional[float] = Field(0.6, gt=0.0)
    """|φ_cmd|, |θ_cmd| limit (rad); null: no limit."""
    thrust_max_mps2: Optional[float] = Field(19.62, gt=0.0)
    """a_T,max (m/s², thrust per unit mass); a_T is saturated to [0, a_T,max]; null: no limit."""
    motor_lag_s: float = Field(0.02, ge=0.0)
    """τ_T (s): first-order lag of the collective thrust (0: none)."""
    linear_drag: Triple = [0.1, 0.1, 0.1]
    """K_lin diagonal (1/s) on the air-relative velocity."""
    quadratic_drag: float = Field(0.01, ge=0.0)
    """c_q (1/m): quadratic drag −c_q ‖v_r‖ v_r."""
    integration_step_s: float = Field(0.005, gt=0.0)
    """RK4 step (s); the sample period must be a whole number of steps."""

    @model_validator(mode="after")
    def _drag_nonnegative(self):
        if min(self.linear_drag) < 0:
            raise ValueError(f"linear_drag: must be non-negative, got {self.linear_drag}")
        return self


class SeaParams(_Strict):
    """JONSWAP sea realized as a sum of sinusoids: the deck's heave, roll and pitch."""

    significant_wave_height_m: float = Field(0.0, ge=0.0)
    """H_s (m); 0: calm water (no deck motion)."""
    peak_period_s: float = Field(4.0, gt=0.0)
    """T_p (s): peak period, ω_p = 2π/T_p."""
    gamma: float = Field(3.3, ge=1.0)
    """γ: peak enhancement (1: Pierson–Moskowitz)."""
    direction_deg: float = 0.0
    """Direction the waves travel towards (deg, counter-clockwise from +x)."""
    components: int = Field(100, ge=1)
    """Number of sinusoids (frequencies randomized inside equal bins of the band)."""
    band: Pair = [0.5, 3.0]
    """[low, high] frequency band in units of ω_p; roll and pitch follow the wave slope of
    these components, so the slope's size depends on the upper edge."""
    roll_gain: float = Field(1.0, ge=0.0)
    """Roll RAO: roll = gain × wave slope across the hull (small catamarans roll more)."""
    pitch_gain: float = Field(1.0, ge=0.0)
    """Pitch RAO: pitch = gain × wave slope along the hull."""
    heave_gain: float = Field(1.0, ge=0.0)
    """Heave RAO: a short hull follows the surface (≈ 1)."""
    pad_lever_arm_m: Triple = [0.0, 0.0, 0.0]
    """r_pad = (x_p, y_p, z_p) (m): the pad centre from the boat's centre of motion in the body
    frame (x forward, y left, z up). It belongs to the world: the USV's messages keep its
    centre-of-motion position."""

    @model_validator(mode="after")
    def _band_ordered(self):
        low, high = self.band
        if not 0.0 < low < high:
            raise ValueError(f"band: must satisfy 0 < low < high, got {self.band}")
        return self


class WindParams(_Strict):
    """Mean wind plus MIL-F-8785C Dryden turbulence acting on the UAV through its drag."""

    mean_mps: Pair = [0.0, 0.0]
    """[vx, vy] (m/s): the mean wind (the air's velocity)."""
    turbulence: Literal["none", "auto", "light", "moderate", "severe"] = "none"
    """`auto`: intensities from W₂₀ = the mean wind's speed; `light|moderate|severe`: W₂₀ =
    15/30/45 kt sets the intensities only, independently of the mean wind."""
    min_advection_mps: float = Field(1.0, gt=0.0)
    """Lowest speed V (m/s) advecting the frozen turbulence (a hovering vehicle)."""


class SensorParams(_Strict):
    """What the agents measure: noisy, delayed fixes at a rate, optionally Kalman-filtered."""

    position_sigma_m: Pair = [0.0, 0.0]
    """[horizontal, vertical] σ (m) of the position fixes (the UAV's height is measured
    relative to the moving pad)."""
    velocity_sigma_mps: float = Field(0.0, ge=0.0)
    """σ (m/s) of every velocity component of a fix."""
    rate_hz: Optional[float] = Field(None, gt=0.0)
    """Fix rate (Hz); its period must be a whole number of sample periods; null: every step."""
    latency_s: float = Field(0.0, ge=0.0)
    """Age of a fix when the agent gets it (s); a whole number of sample periods."""
    estimator: Literal["none", "kalman"] = "none"
    """`none`: the agents get the latest fix as it is; `kalman`: a linear Kalman filter per
    vehicle on the controller's own model fills in between fixes."""
    process_sigma_mps2: float = Field(2.0, gt=0.0)
    """σ (m/s²) of the white acceleration the Kalman filter assumes (its process noise)."""

    @model_validator(mode="after")
    def _sigmas_nonnegative(self):
        if min(self.position_sigma_m) < 0:
            raise ValueError("position_sigma_m: must be non-negative, got "
                             f"{self.position_sigma_m}")
        return self


class TouchdownParams(_Strict):
    """When a touchdown on the moving pad counts as a landing."""

    max_relative_speed_mps: float = Field(0.5, gt=0.0)
    """Largest descent speed relative to the pad (m/s) at touchdown (faster: hard landing)."""
    max_pad_tilt_deg: float = Field(10.0, gt=0.0)
    """Largest pad tilt (deg) at touchdown (more: tilted deck)."""


class WorldParams(_Strict):
    """The simulated world; its defaults are the controllers' own calm, noise-free model."""

    seed: Optional[int] = None
    """Seed of the world's random streams (sea, wind, sensors); null: the run's seed."""
    uav: QuadrotorParams = QuadrotorParams()
    """The UAV plant."""
    sea: SeaParams = SeaParams()
    """Waves under the deck."""
    wind: WindParams = WindParams()
    """Wind acting on the UAV."""
    sensors: SensorParams = SensorParams()
    """Measurements and estimation."""
    touchdown: TouchdownParams = TouchdownParams()
    """Landing criteria relative to the moving pad."""


def _location(error: dict, prefix: str) -> str:
    parts = [prefix] + [f"[{p}]" if isinstance(p, int) else f".{p}" for p in error["loc"]]
    return "".join(parts).replace(".[", "[")


def world_from_dict(data: Any, prefix: str = "world") -> WorldParams:
    """Validate the ``world:`` mapping; errors are one line, ``world.key: message``."""
    try:
        return WorldParams.model_validate({} if data is None else data)
    except ValidationError as exc:
        error = exc.errors()[0]
        message = error["msg"].removeprefix("Value error, ")
        if ": " in message and error["type"] == "value_error":
            # A model validator names its own field: "band: must ...".
            key, message = message.split(": ", 1)
            error = {**error, "loc": (*error["loc"], key)}
        got = "" if error["type"] == "value_error" else f", got {error.get('input')!r}"
        raise ConfigError(f"{_location(error, prefix)}: {message}{got}") from None
