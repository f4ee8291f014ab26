# Closed-loop check of an opt-in solver lever (README: Benchmarks, the vertical QP): sea
# state 3 with random wind, sensor noise and geometry, flown by the paper's formulation. Its
# twin vertical-levers-ss3-relaxed.yaml flies the same draws (same seed and vary) with (2)'s
# stage-0 rows relaxed; scripts/compare_campaigns.py pairs them (McNemar).
base: ../scenarios/sea_state_3.yaml
algorithms: [distributed, cascade]
runs: 30
seed: 2121
vary:
  world.wind.mean_mps: {uniform: [[-6.0, -6.0], [6.0, 6.0]]}
  world.wind.turbulence: {choice: [none, auto, light]}
  world.sensors.position_sigma_m: {uniform: [[0.005, 0.01], [0.05, 0.08]]}
  world.sensors.velocity_sigma_mps: {uniform: [0.02, 0.15]}
  initial.usv.position: {uniform: [[-15.0, -15.0], [15.0, 15.0]]}
