"""Schema section ``world:``: what the vehicles really do and what the agents can measure.

Defaults are today's world — the controllers' own linear models, calm water, still air,
perfect and immediate state knowledge — so every existing result is a run of this world.
Physics and parameter sources: ``WORLD.md``; the code is in :mod:`dmpc_codegen.world`.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import AfterValidator, model_validator

from .fields import ConfigModel, Positive, Range, RuleError, vector
from .vehicles import UAVParams

KNOT_MPS = 1852.0 / 3600.0
"""One knot in m/s."""
W20_KT = {"light": 15.0, "moderate": 30.0, "severe": 45.0}
"""W₂₀ (kt) of the named Dryden turbulence levels (MIL-F-8785C)."""
GRAVITY = 9.81
"""g (m/s²); ``models.GRAVITY`` is this one (config is below models)."""
MIN_PEAK_PERIOD_S = 0.5
"""Shortest T_p (s): λ_p = g T_p²/2π = 0.39 m. Shorter waves are ripples that move no hull,
far below any sea state's peak (sea state 1, H_s ≈ 0.1 m: T_p ≥ 3.6 √0.1 ≈ 1.1 s); below it
ω_p grows without bound (T_p = 1e-300 made the calm sea NaN)."""
MAX_STEEPNESS = 1.0 / 7.0
"""H_s / λ_p bound: a wave steeper than 1/7 breaks (Michell's limit H/λ ≈ 0.142), λ_p the
deep-water peak wavelength g T_p²/2π. Steeper seas do not exist; they made pad speeds of
10⁶ m/s (H_s 0.5 m, T_p 0.001 s)."""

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
    """RK4 step (s); the sample period must be a whole number of steps, at most 1000 of them,
    and RK4 must be stable on the plant's fastest linearised mode (drag at the largest
    airspeed, the attitude, vertical-speed and motor loops): step·|λ| ≤ 0.8·2.785 for a
    decaying mode."""


def _band_ordered(band: tuple[float, ...]) -> tuple[float, ...]:
    if not 0.0 < band[0] < band[1]:
        raise ValueError(f"must satisfy 0 < low < high, got {list(band)}")
    return band


class SeaParams(ConfigModel):
    """JONSWAP sea realized as a sum of sinusoids: the deck's heave, roll and pitch."""

    significant_wave_height_m: Annotated[float, Range(ge=0, le=20.0)] = 0.0
    """H_s (m); 0: calm water (no deck motion). Sea states (WMO): 2 0.1–0.5, 3 0.5–1.25,
    4 1.25–2.5. At most λ_p/7 = g T_p²/(14π) with T_p = ``peak_period_s`` (steeper waves
    break; a rule between two keys, enforced by ``check``)."""
    peak_period_s: Annotated[float, Range(ge=MIN_PEAK_PERIOD_S, le=30.0)] = 4.0
    """T_p (s): peak period, ω_p = 2π/T_p (wind sea: 3.6–5 √H_s). With H_s it must make a
    sea that exists: H_s ≤ λ_p/7, λ_p = g T_p²/2π (e.g. H_s 0.9 m needs T_p ≥ 2.0 s)."""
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
    slope ≈ 0.10 rad at 3 ω_p, 0.15 rad at 10 ω_p). Must satisfy 0 < low < high: a rule
    between the two entries, which JSON Schema cannot state (``check`` enforces it)."""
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
    current_mps: vector(2, Annotated[float, Range(ge=-5.0, le=5.0)]) = (0.0, 0.0)
    """[vx, vy] (m/s): the surface current, |c| ≤ 5 m/s per axis. The boat's drag acts on
    its speed through the water, v − c: an acceleration k_d·c the USV's model does not know."""
    wave_drift_mps2_per_m2: Annotated[float, Range(ge=0, le=1.0)] = 0.0
    """Mean second-order wave drift on the boat (m/s² per m² of H_s²), along
    ``direction_deg``: a slowly varying push the USV's model does not know (0: none)."""

    @model_validator(mode="after")
    def _sea_exists(self) -> SeaParams:
        wavelength = GRAVITY * self.peak_period_s**2 / (2 * math.pi)
        if self.significant_wave_height_m > MAX_STEEPNESS * wavelength:
            raise RuleError("significant_wave_height_m", (
                f"must be at most λ_p/7 = {MAX_STEEPNESS * wavelength:.3g} m (steeper waves "
                f"break; λ_p = g T_p²/2π = {wavelength:.3g} m at {{prefix}}peak_period_s "
                f"{self.peak_period_s:g} s), got {self.significant_wave_height_m:g}"))
        return self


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
    history_s: Annotated[float, Range(ge=0, le=600.0)] = 0.0
    """How long (s) the sensor has been sampling when the run starts: samples from t = −history_s
    on, all delivered at the first reading (a boat measures its deck before the UAV arrives;
    0: it starts with the run, and the deck predictor warms up during the approach)."""


class SensorParams(ConfigModel):
    """What the agents measure: noisy, delayed fixes at a rate, optionally Kalman-filtered."""

    position_sigma_m: vector(2, Sigma) = (0.0, 0.0)
    """[horizontal, vertical] σ (m) of the position fixes; the UAV's height is measured
    relative to the moving pad (RTK: 0.01–0.02, 0.02–0.03)."""
    velocity_sigma_mps: Sigma = 0.0
    """σ (m/s) of every velocity component of a fix (RTK ≈ 0.05)."""
    rate_hz: Annotated[float, Range(gt=0, le=1000.0)] | None = None
    """Fix rate (Hz); its period 1/rate_hz must be a whole number of sample periods
    (``sample_time``), so at most 1/sample_time (at 0.05 s: 20, 10, 6.67, 5, … Hz; 1000 Hz is
    refused; a rule between two keys, enforced by ``check``); null: every step."""
    latency_s: Annotated[float, Range(ge=0, le=10.0)] = 0.0
    """Age of a fix when it arrives (s), any value: the agent gets it at the first step at or
    after its arrival (0.06 s at T_s 0.05 s: 2 steps late); a Kalman filter corrects at the
    instant the fix was taken."""
    estimator: Literal["none", "kalman", "kalman_disturbance"] = "none"
    """``none``: the agents get the latest fix as it is; ``kalman``: a linear Kalman filter per
    vehicle on the controller's own model fills in between fixes and bridges the latency;
    ``kalman_disturbance``: that filter with a random-walk acceleration per velocity state
    (a navigation filter that does not lag a steady wind or current across the latency)."""
    process_sigma_mps2: Annotated[float, Range(gt=0, le=100.0)] = 2.0
    """σ (m/s²) of the white acceleration the Kalman filter assumes (its process noise)."""
    disturbance_sigma_mps2: Annotated[float, Range(gt=0, le=100.0)] = 0.5
    """``kalman_disturbance``: σ (m/s² per √s) of its disturbance's random walk."""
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

    seed: Annotated[int, Range(ge=0, lt=2**64)] | None = None
    """Seed of the world's random streams (sea, wind, sensors), 0 ≤ seed < 2⁶⁴ like ``seed``;
    null: the run's ``seed``."""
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
    if not _whole_periods(sample_time, uav.integration_step_s):
        return ("world.uav.integration_step_s", f"sample_time ({sample_time:g} s) must be a "
                f"whole number of integration steps, got {uav.integration_step_s:g}")
    return None


def w20_mps(params: WindParams) -> float:
    """W₂₀ (m/s) that sets the turbulence intensities."""
    if params.turbulence == "auto":
        return float(np.hypot(*params.mean_mps))
    return W20_KT.get(params.turbulence, 0.0) * KNOT_MPS


RK4_REAL_LIMIT = 2.785
"""RK4's real-axis stability limit: |R(−2.785)| = 1 for R(z) = 1 + z + z²/2 + z³/6 + z⁴/24,
the factor a step of h multiplies a mode e^{λt} by (z = hλ)."""
RK4_MARGIN = 0.8
"""Fraction of RK4's stability region a step may use: hλ/0.8 must still be stable, i.e.
h|λ| ≤ 2.23 for a decaying real mode (R(−2.23) = 0.42 > 0: no sign-flipping either)."""
MAX_SUBSTEPS = 1000
"""Most RK4 steps per sample period: one T_s is one unrolled CasADi Function (measured: 1000
steps take 1.4 s to build and 4 ms per T_s; 1e-300 s steps never finished building)."""
TURBULENCE_SIGMAS = 4.0
"""Gusts counted in the largest airspeed: 4 σ_u of the Dryden turbulence."""


def largest_airspeed(world: WorldParams, uav: UAVParams) -> float:
    """V (m/s) bounding the UAV's airspeed: its speed limits (``uav.max_speed`` per horizontal
    component, ``uav.vertical.speed_bounds``) plus the mean wind and 4 σ_u of the turbulence
    (σ_u ≤ 0.1 W₂₀ / 0.177^0.4, the Dryden intensity at its lowest altitude)."""
    wind, w20 = world.wind, w20_mps(world.wind)
    vehicle = math.hypot(math.sqrt(2) * uav.max_speed, max(map(abs, uav.vertical.speed_bounds)))
    return vehicle + math.hypot(*wind.mean_mps) + TURBULENCE_SIGMAS * 0.1 * w20 / 0.177**0.4


def quadrotor_modes(params: QuadrotorParams, uav: UAVParams,
                    airspeed: float) -> list[tuple[str, complex]]:
    """(what, λ) of the quadrotor's fastest modes, linearised: the drag −K_lin − 2 c_q V per
    axis (the Jacobian of c_q ‖v‖ v has largest eigenvalue 2 c_q ‖v‖), the roll and pitch
    loops −1/τ, and the vertical-speed loop with the motor lag (the tilt's 1/(cos φ cos θ)
    cancels in ẇ): ẇ = a_T − d_z w, ȧ_T = −(w/τ_w + a_T)/τ_T."""
    quad = 2 * params.quadratic_drag * airspeed
    drag = [k + quad for k in params.linear_drag]
    what = f"drag (linear_drag + 2·quadratic_drag·V, V = {airspeed:.3g} m/s)"
    modes = [(f"{axis} {what}", complex(-d)) for axis, d in zip("xy", drag)]
    modes += [(f"{name} loop (1/{name})", complex(-1 / tau)) for name, tau in
              (("tau_roll_s", params.tau_roll_s), ("tau_pitch_s", params.tau_pitch_s))
              if tau > 0]
    tau_w, lag = uav.vertical.tau_w, params.motor_lag_s
    vertical = f"vertical loop (z {what}, uav.vertical.tau_w, motor_lag_s)"
    if lag == 0:
        return modes + [(vertical, complex(-(drag[2] + 1 / tau_w)))]
    jacobian = np.array([[-drag[2], 1.0], [-1 / (tau_w * lag), -1 / lag]])
    return modes + [(vertical, complex(lam)) for lam in np.linalg.eigvals(jacobian)]


def _rk4_stable(z: complex) -> bool:
    return abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24) <= 1.0


def quadrotor_stability_rule(world: WorldParams, uav: UAVParams, sample_time: float):
    """(key, message) when RK4 at ``integration_step_s`` is not stable (with margin) on the
    quadrotor's linearised modes or takes more than MAX_SUBSTEPS per sample period; else None."""
    step = world.uav.integration_step_s
    key = "world.uav.integration_step_s"
    if sample_time / step > MAX_SUBSTEPS * (1 + 1e-9):
        return key, (f"must be at least sample_time/{MAX_SUBSTEPS} = "
                     f"{sample_time / MAX_SUBSTEPS:g} s (RK4 steps per sample period), "
                     f"got {step:g}")
    if world.uav.model != "quadrotor":
        return None
    for what, lam in quadrotor_modes(world.uav, uav, largest_airspeed(world, uav)):
        if not _rk4_stable(step * lam / RK4_MARGIN):
            limit = RK4_MARGIN * RK4_REAL_LIMIT / abs(lam)
            return key, (f"RK4 is unstable on the {what}: |λ| = {abs(lam):.4g} 1/s, "
                         f"step·|λ| = {step * abs(lam):.3g}, beyond {RK4_MARGIN:g} of RK4's "
                         f"stability region (real-axis limit {RK4_REAL_LIMIT}; try a step "
                         f"≤ {limit:.3g} s), got {step:g}")
    return None


def world_rule(world: WorldParams, uav: UAVParams,
               sample_time: float) -> tuple[str, str] | None:
    """(key, message) of the first world rule the config breaks (timing, RK4), or None."""
    return (quadrotor_stability_rule(world, uav, sample_time)
            or world_timing_rule(world, sample_time))
