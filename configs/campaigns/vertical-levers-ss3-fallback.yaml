# Twin of vertical-levers-ss3.yaml (same draws) with problem (2)'s stage-0 rows relaxed and
# an iteration budget of 40 with PIQP as the fallback (configs/solver/sea_state_3-vertical-fallback-40.yaml).
base: ../solver/sea_state_3-vertical-fallback-40.yaml
algorithms: [distributed, cascade]
runs: 30
seed: 2121
vary:
  world.wind.mean_mps: {uniform: [[-6.0, -6.0], [6.0, 6.0]]}
  world.wind.turbulence: {choice: [none, auto, light]}
  world.sensors.position_sigma_m: {uniform: [[0.005, 0.01], [0.05, 0.08]]}
  world.sensors.velocity_sigma_mps: {uniform: [0.02, 0.15]}
  initial.usv.position: {uniform: [[-15.0, -15.0], [15.0, 15.0]]}
