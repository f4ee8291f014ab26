# Calm water, still air, but the real vehicle: the quadrotor plant (attitude loops τ = 0.2 s,
# motor lag, drag, tilt and thrust limits) and RTK fixes (1.5 cm / 2.5 cm, 0.05 m/s, 10 Hz,
# 0.1 s late) through a Kalman filter on the controllers' own models.
extends: nominal.yaml
world:
  uav:
    model: quadrotor
  sensors:
    position_sigma_m: [0.015, 0.025]
    velocity_sigma_mps: 0.05
    rate_hz: 10.0
    latency_s: 0.1
    estimator: kalman
