# 150 more draws (seed 2122) of vertical-levers-ss3.yaml's distribution, for McNemar's power:
# the paper's formulation; its twin vertical-levers-ss3-150-fallback.yaml.
base: ../scenarios/sea_state_3.yaml
algorithms: [distributed, cascade]
runs: 150
seed: 2122
vary:
  world.wind.mean_mps: {uniform: [[-6.0, -6.0], [6.0, 6.0]]}
  world.wind.turbulence: {choice: [none, auto, light]}
  world.sensors.position_sigma_m: {uniform: [[0.005, 0.01], [0.05, 0.08]]}
  world.sensors.velocity_sigma_mps: {uniform: [0.02, 0.15]}
  initial.usv.position: {uniform: [[-15.0, -15.0], [15.0, 15.0]]}
