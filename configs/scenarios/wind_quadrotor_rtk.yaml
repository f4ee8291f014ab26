# The quadrotor + RTK + Kalman world of calm_quadrotor_rtk.yaml, and the UAV does not descend
# below h_s until it holds a plan the USV sent (safety.require_usv_plan): the base of the wind
# campaign (configs/campaigns/wind.yaml), which draws the wind, current and sea on top.
# Its navigation filter carries a disturbance state (kalman_disturbance), as an autopilot's
# IMU-aided filter does not lag a steady wind across the fixes' latency (a plain one, 0.1 s
# late at 10 Hz, left distributed 0.31 m off the pad in a steady 11.7 m/s wind); and problems
# (2) and (4) plan with d̄ + 0.2 m (safety.distance_backoff_m) against the estimates' error
# on the region's ramp; with the estimate on, its random walk is 1.2 m/s² per √s, fast enough
# to follow moderate turbulence (README: Wind).
extends: calm_quadrotor_rtk.yaml
world:
  sensors:
    estimator: kalman_disturbance
estimation:
  disturbance_sigma_mps2: 1.2
safety:
  require_usv_plan: true
  distance_backoff_m: 0.2
