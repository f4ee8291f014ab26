# The issue's calm-water cell on its own: sea state 0 (no waves), mean wind 0–10 m/s from every
# direction with turbulence none / light / moderate, a current 0–1 m/s from every direction,
# RTK-class noise and random geometry as wind.yaml, the disturbance estimate on.
# wind.yaml drew 60 such draws; "landed ≥ 99 %" needs more than 60 to be said with a Wilson
# lower bound near it (150 of 150 gives 97.5 %).
# Run: dmpc-codegen campaign run configs/campaigns/wind-calm.yaml --out runs/wind-calm --workers 1
base: ../scenarios/wind_quadrotor_rtk.yaml
algorithms: [distributed, cascade]
runs: 150
seed: 2035
vary:
  estimation.disturbance: {choice: ["on"]}
  world.wind.mean_mps: {polar: {speed: [0.0, 10.0], direction_deg: [0.0, 360.0]}}
  world.wind.turbulence: {choice: [none, light, moderate]}
  world.sea: {choice: [{significant_wave_height_m: 0.0, peak_period_s: 4.0, direction_deg: 45.0}]}
  world.sea.current_mps: {polar: {speed: [0.0, 1.0], direction_deg: [0.0, 360.0]}}
  world.sensors.position_sigma_m: {uniform: [[0.005, 0.01], [0.05, 0.08]]}
  world.sensors.velocity_sigma_mps: {uniform: [0.02, 0.15]}
  initial.usv.position: {uniform: [[-15.0, -15.0], [15.0, 15.0]]}
