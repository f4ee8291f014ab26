# wind-10.yaml's cell (same seed and vary: the same draws) flown with what to fly at sea,
# at_sea.yaml: the predicted deck and its timed touchdown (a commit needs d ≤ d_l − 0.25 m and
# the UAV settled at the decision height), on top of the same wind world. Paired with
# wind-10.yaml's runs draw by draw (scripts/wind_bins.py FOLDER_A FOLDER_B).
# Run: dmpc-codegen campaign run configs/campaigns/wind-10-at-sea.yaml --out runs/wind-10-at-sea --workers 2
base: ../scenarios/at_sea.yaml
algorithms: [distributed, cascade]
runs: 60
seed: 2031
vary:
  estimation.disturbance: {choice: ["on"]}
  world.wind.mean_mps: {polar: {speed: [9.0, 11.0], direction_deg: [0.0, 360.0]}}
  world.wind.turbulence: {choice: [moderate]}
  world.sea:
    choice:
      - {significant_wave_height_m: 0.0, peak_period_s: 4.0, direction_deg: 45.0}   # 0: calm
      - {significant_wave_height_m: 0.1, peak_period_s: 1.4, direction_deg: 45.0}   # 1: rippled
      - {significant_wave_height_m: 0.3, peak_period_s: 2.3, direction_deg: 45.0}   # 2: wavelets
      - {significant_wave_height_m: 0.9, peak_period_s: 4.0, direction_deg: 45.0}   # 3: slight
  world.sea.current_mps: {polar: {speed: [0.0, 1.0], direction_deg: [0.0, 360.0]}}
  world.sensors.position_sigma_m: {uniform: [[0.005, 0.01], [0.05, 0.08]]}
  world.sensors.velocity_sigma_mps: {uniform: [0.02, 0.15]}
  initial.usv.position: {uniform: [[-15.0, -15.0], [15.0, 15.0]]}
