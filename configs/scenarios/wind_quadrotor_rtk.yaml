# The quadrotor + RTK + Kalman world of calm_quadrotor_rtk.yaml, and the UAV does not descend
# below h_s until it holds a plan the USV sent (safety.require_usv_plan): the base of the wind
# campaign (configs/campaigns/wind.yaml), which draws the wind, current and sea on top.
extends: calm_quadrotor_rtk.yaml
safety:
  require_usv_plan: true
