# 150 more draws (seed 2122) of vertical-levers-ss3-fallback.yaml's distribution, for McNemar's power:
# (2) with relaxed rows and the 40-iteration budget with the PIQP fallback; twin of vertical-levers-ss3-150.yaml.
base: ../solver/sea_state_3-vertical-fallback-40.yaml
algorithms: [distributed, cascade]
runs: 150
seed: 2122
vary:
  world.wind.mean_mps: {uniform: [[-6.0, -6.0], [6.0, 6.0]]}
  world.wind.turbulence: {choice: [none, auto, light]}
  world.sensors.position_sigma_m: {uniform: [[0.005, 0.01], [0.05, 0.08]]}
  world.sensors.velocity_sigma_mps: {uniform: [0.02, 0.15]}
  initial.usv.position: {uniform: [[-15.0, -15.0], [15.0, 15.0]]}
