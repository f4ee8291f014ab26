# wind-10-at-sea.yaml's draws (same seed and vary) flown with the touchdown window's distance
# rules (at_sea_centred.yaml), without a bound on the wait and with centre_wait_s 10 s.
# Paired with wind-10-at-sea.yaml's runs draw by draw (scripts/wind_bins.py FOLDER_A FOLDER_B).
# Run: dmpc-codegen campaign run configs/campaigns/wind-10-at-sea-centred.yaml --out runs/wind-10-at-sea-centred --workers 1
base: ../scenarios/at_sea_centred.yaml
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
compare:
  landing.centre_wait_s: [null, 10.0]
