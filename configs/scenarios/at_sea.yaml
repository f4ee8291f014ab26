# What a user at sea should fly: the wind world's quadrotor + RTK with the disturbance-state
# Kalman filter, the d̄ + 0.2 m back-off and require_usv_plan (wind_quadrotor_rtk.yaml), the
# controllers' disturbance estimate on, and the predicted deck: the USV predicts its pad and
# the UAV times its touchdown with it (README: Landing on a moving deck).
# history_s 120: a boat at sea has measured its deck for minutes before the UAV arrives, and
# the regression predictor's error halves after its first minute (sea state 4, vertical speed
# 2 s ahead: 0.168 m/s RMS in the first minute, 0.085 after it). On the seed-2026 dev draws
# (sea states 3-4, 27 pairs) 120 s against 30 s: closing p95 0.27 vs 0.30 m/s, tilt p95 5.0 vs
# 5.8°, but landing time p95 25.6 vs 19.2 s (a better tilt forecast opens fewer windows).
# The window refuses a contact on a deck predicted to rise faster than 0.3 m/s or to
# accelerate upward faster than 0.3 m/s² there (a crest or a descending deck): a commit at a
# trough was caught by the deck rising into the UAV (sea state 5, 10.2°).
# touchdown_push_m 0.05: a committed UAV whose own height estimate reads the pad (within the
# landing tolerance) and has not touched down aims 5 cm below it, so it keeps descending to
# contact: on the held-out sea-state-3 draws (sea-states-at-sea.yaml --limit 120) landed 60/60
# and 60/60 against 59/60 and 58/60 (draw 31 of both hovered 5-10 cm over the deck until it
# tilted to 10.4°), closing p95 0.27 / 0.36 m/s unchanged, tilt p95 6.1 / 5.5° against
# 6.1 / 7.4°; on the 80 dev draws 79/80 both, closing p95 0.26 -> 0.27 m/s, tilt p95 5.6° both.
extends: wind_quadrotor_rtk.yaml
world:
  sensors:
    deck:
      history_s: 120.0
estimation:
  disturbance: "on"
landing:
  deck: predicted
  max_pad_rise_mps: 0.3
  max_pad_accel_mps2: 0.3
  touchdown_push_m: 0.05
