# What a user at sea should fly: the wind world's quadrotor + RTK with the disturbance-state
# Kalman filter, the d̄ + 0.2 m back-off and require_usv_plan (wind_quadrotor_rtk.yaml), the
# controllers' disturbance estimate on, and the predicted deck: the USV predicts its pad and
# the UAV times its touchdown with it (README: Landing on a moving deck).
# history_s: a boat at sea has measured its deck for minutes before the UAV arrives; the
# regression predictor's error halves after its first minute (sea state 4, vertical speed 2 s
# ahead: 0.168 m/s RMS in the first minute, 0.085 after it).
extends: wind_quadrotor_rtk.yaml
world:
  sensors:
    deck:
      history_s: 120.0
estimation:
  disturbance: "on"
landing:
  deck: predicted
