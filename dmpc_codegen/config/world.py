"""Schema section ``world:``: what the vehicles really do and what the agents can measure.

Defaults are today's world — the controllers' own linear models, calm water, still air,
perfect and immediate state knowledge — so every existing result is a run of this world.
Physics and parameter sources: ``WORLD.md``; the code is in :mod:`dmpc_codegen.world`.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import AfterValidator

from .fields import ConfigModel, Positive, Range, vector

KNOT_MPS = 1852.0 / 3600.0
"""One knot in m/s."""

Gain = Annotated[float, Range(ge=0, le=100.0)]
TimeConstant = Annotated[float, Range(ge=0, le=10.0)]
"""A loop time constant (s); 0 makes the loop ideal."""
Drag = Annotated[float, Range(ge=0, le=100.0)]
WindSpeed = Annotated[float, Range(ge=-50.0, le=50.0)]
Sigma = Annotated[float, Range(ge=0, le=100.0)]


class QuadrotorParams(ConfigModel):
    """The UAV plant: ``linear`` (the controller's own model) or a quadrotor."""

    model: Literal["linear", "quadrotor"] = "linear"
    """``linear``: the discretized models the MPC predicts with; ``quadrotor``: the 3-D
    vehicle whose attitude and vertical-speed loops the paper's models abstract."""
    tau_roll_s: TimeConstant = 0.2
    """τ_φ (s): first-order roll loop time constant (0: ideal, φ = k_φ φ_cmd)."""
    tau_pitch_s: TimeConstant = 0.2
    """τ_θ (s): first-order pitch loop time constant (0: ideal, θ = k_θ θ_cmd)."""
    k_roll: Annotated[float, Range(gt=0, le=10.0)] = 1.0
    """k_φ: steady-state gain of the roll loop."""
    k_pitch: Annotated[float, Range(gt=0, le=10.0)] = 1.0
    """k_θ: steady-state gain of the pitch loop."""
    tilt_max_rad: Annotated[float, Range(gt=0, le=1.5)] | None = 0.6
    """|φ_cmd|, |θ_cmd| limit (rad); null: no limit."""
    thrust_max_mps2: Annotated[float, Range(gt=0, le=200.0)] | None = 19.62
    """a_T,max (m/s², thrust per unit mass; ≈ 2 g); a_T is saturated to [0, a_T,max];
    null: no limit."""
    motor_lag_s: TimeConstant = 0.02
    """τ_T (s): first-order lag of the collective thrust (0: none)."""
    linear_drag: vector(3, Drag) = (0.1, 0.1, 0.1)
    """K_lin diagonal (1/s) on the air-relative velocity."""
    quadratic_drag: Annotated[float, Range(ge=0, le=10.0)] = 0.01
    """c_q (1/m): quadratic drag −c_q ‖v_r‖ v_r."""
    integration_step_s: Annotated[float, Range(gt=0, le=1.0)] = 0.005
    """RK4 step (s); the sample period must be a whole number of steps."""


def _band_ordered(band: tuple[float, ...]) -> tuple[float, ...]:
    if not 0.0 < band[0] < band[1]:
        raise ValueError(f"must satisfy 0 < low < high, got {list(band)}")
    return band


class SeaParams(ConfigModel):
    """JONSWAP sea realized as a sum of sinusoids: the deck's heave, roll and pitch."""

    significant_wave_height_m: Annotated[float, Range(ge=0, le=20.0)] = 0.0
    """H_s (m); 0: calm water (no deck motion). Sea states (WMO): 2 0.1–0.5, 3 0.5–1.25,
    4 1.25–2.5."""
    peak_period_s: Annotated[float, Range(gt=0, le=30.0)] = 4.0
    """T_p (s): peak period, ω_p = 2π/T_p (wind sea: 3.6–5 √H_s)."""
    gamma: Annotated[float, Range(ge=1.0, le=10.0)] = 3.3
    """γ: JONSWAP peak enhancement (1: Pierson–Moskowitz)."""
    direction_deg: Annotated[float, Range(ge=-360.0, le=360.0)] = 0.0
    """Direction the waves travel towards (deg, counter-clockwise from +x)."""
    components: Annotated[int, Range(ge=1, le=2000)] = 100
    """Number of sinusoids (frequencies randomized inside equal bins of the band)."""
    band: Annotated[vector(2, Annotated[float, Range(gt=0, le=100.0)]),
                    AfterValidator(_band_ordered)] = (0.5, 3.0)
    """[low, high] frequency band (units of ω_p) of the components; roll and pitch follow the
    wave slope of these components, so their size grows with the upper edge (sea state 3:
    slope ≈ 0.10 rad at 3 ω_p, 0.15 rad at 10 ω_p)."""
    roll_gain: Gain = 1.0
    """Roll RAO: roll = gain × wave slope across the hull (small catamarans roll more)."""
    pitch_gain: Gain = 1.0
    """Pitch RAO: pitch = gain × wave slope along the hull."""
    heave_gain: Gain = 1.0
    """Heave RAO: a hull short against the waves follows the surface (≈ 1)."""
    pad_lever_arm_m: vector(3, Annotated[float, Range(ge=-100.0, le=100.0)]) = (0.0, 0.0, 0.0)
    """r_pad = (x_p, y_p, z_p) (m): pad centre from the boat's centre of motion, body frame
    (x forward, y left, z up). It belongs to the world: the USV's messages keep its
    centre-of-motion position, what the MPC aims at."""


class WindParams(ConfigModel):
    """Mean wind plus MIL-F-8785C Dryden turbulence, acting on the UAV through its drag."""

    mean_mps: vector(2, WindSpeed) = (0.0, 0.0)
    """[vx, vy] (m/s): the mean wind (the air's velocity)."""
    turbulence: Literal["none", "auto", "light", "moderate", "severe"] = "none"
    """``auto``: Dryden intensities from W₂₀ = the mean wind's speed; ``light|moderate|severe``:
    W₂₀ = 15/30/45 kt sets the intensities only, independently of the mean wind."""
    min_advection_mps: Annotated[float, Range(gt=0, le=50.0)] = 1.0
    """Lowest speed V (m/s) advecting the frozen turbulence (a hovering vehicle)."""


class DeckSensorParams(ConfigModel):
    """The USV's measurement of its own deck (RTK + IMU/AHRS class): the pad's height and
    vertical speed, the boat's roll and pitch, sampled on the sensor's own clock (t_j =
    j / rate_hz) and delivered at the first control step at or after t_j + latency_s, so
    neither the period nor the latency has to be whole sample periods. Only the USV gets it;
    the defaults are assumed class values (WORLD.md, "Sensing and predicting the deck")."""

    rate_hz: Annotated[float, Range(gt=0, le=1000.0)] = 50.0
    """Sample rate (Hz): INS/AHRS outputs 50–100 Hz."""
    heave_sigma_m: Sigma = 0.02
    """σ (m) of the pad height: RTK vertical σ 0.02–0.03 m (u-blox ZED-F9P class) fused with
    the IMU's vertical acceleration (heave estimation: RMSE ≤ max(5 cm, 5 % of the
    significant heave), arXiv 2606.02771)."""
    vertical_speed_sigma_mps: Sigma = 0.05
    """σ (m/s) of the pad's vertical speed: RTK velocity σ ≈ 0.05 m/s."""
    attitude_sigma_deg: Annotated[float, Range(ge=0, le=90.0)] = 0.2
    """σ (deg) of roll and pitch: AHRS 0.1–0.3°."""
    latency_s: Annotated[float, Range(ge=0, le=10.0)] = 0.06
    """Age (s) of a sample when the USV gets it: RTK 50–100 ms (0.06 s is common); any value,
    not only whole sample periods."""


class SensorParams(ConfigModel):
    """What the agents measure: noisy, delayed fixes at a rate, optionally Kalman-filtered."""

    position_sigma_m: vector(2, Sigma) = (0.0, 0.0)
    """[horizontal, vertical] σ (m) of the position fixes; the UAV's height is measured
    relative to the moving pad (RTK: 0.01–0.02, 0.02–0.03)."""
    velocity_sigma_mps: Sigma = 0.0
    """σ (m/s) of every velocity component of a fix (RTK ≈ 0.05)."""
    rate_hz: Annotated[float, Range(gt=0, le=1000.0)] | None = None
    """Fix rate (Hz); its period must be a whole number of sample periods; null: every step."""
    latency_s: Annotated[float, Range(ge=0, le=10.0)] = 0.0
    """Age of a fix when the agent gets it (s); a whole number of sample periods."""
    estimator: Literal["none", "kalman"] = "none"
    """``none``: the agents get the latest fix as it is; ``kalman``: a linear Kalman filter per
    vehicle on the controller's own model fills in between fixes and bridges the latency."""
    process_sigma_mps2: Annotated[float, Range(gt=0, le=100.0)] = 2.0
    """σ (m/s²) of the white acceleration the Kalman filter assumes (its process noise)."""
    deck: DeckSensorParams = DeckSensorParams()
    """The USV's deck sensor (pad height, vertical speed, roll, pitch)."""


class TouchdownParams(ConfigModel):
    """When a touchdown on the moving pad counts as a landing."""

    max_relative_speed_mps: Positive = 0.5
    """Largest closing speed (m/s) between UAV and pad at touchdown (faster: hard landing)."""
    max_pad_tilt_deg: Annotated[float, Range(gt=0, le=90.0)] = 10.0
    """Largest pad tilt (deg) at touchdown (more: tilted deck)."""


class WorldParams(ConfigModel):
    """The simulated world; its defaults are the controllers' own calm, noise-free model."""

    seed: Annotated[int, Range(ge=0)] | None = None
    """Seed of the world's random streams (sea, wind, sensors); null: the run's ``seed``."""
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


def _whole_periods(value: float, sample_time: float) -> bool:
    return abs(round(value / sample_time) * sample_time - value) <= 1e-9 and value > 0


def world_timing_rule(world: WorldParams, sample_time: float) -> tuple[str, str] | None:
    """(key, message) of the first world period that is not whole sample periods, or None."""
    sensors, uav = world.sensors, world.uav
    if sensors.rate_hz is not None and not _whole_periods(1.0 / sensors.rate_hz, sample_time):
        return ("world.sensors.rate_hz", f"its period 1/rate_hz must be a whole number of "
                f"sample periods ({sample_time:g} s), got {sensors.rate_hz:g} Hz")
    if sensors.latency_s > 0 and not _whole_periods(sensors.latency_s, sample_time):
        return ("world.sensors.latency_s", f"must be a whole number of sample periods "
                f"({sample_time:g} s), got {sensors.latency_s:g}")
    if not _whole_periods(sample_time, uav.integration_step_s):
        return ("world.uav.integration_step_s", f"sample_time ({sample_time:g} s) must be a "
                f"whole number of integration steps, got {uav.integration_step_s:g}")
    return None
