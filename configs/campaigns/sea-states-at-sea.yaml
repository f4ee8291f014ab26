# What a user at sea should fly (configs/scenarios/at_sea.yaml: the wind world's estimator,
# the disturbance estimate, the predicted deck with its timing, a deck measured for 120 s) on
# sea-states-deck.yaml's draws: the same seed 2027, vary and grid, so draw i has the same wind,
# sea and geometry, and pairs with that campaign's landing.deck: fixed arm (the paper) on the
# same draw; no compared factor. Sea states 3, 4, 5 first (then 2, 1, 0).
# Run: dmpc-codegen campaign run configs/campaigns/sea-states-at-sea.yaml --out runs/sea-states-at-sea --workers 2
# Table: python scripts/deck_campaign_table.py runs/sea-states-at-sea runs/sea-states-calm --paired runs/sea-states-deck
base: ../scenarios/at_sea.yaml
algorithms: [distributed, cascade]
runs: 60
seed: 2027
vary:
  world.sea:
    grid:
      - {significant_wave_height_m: 0.9, peak_period_s: 4.0, direction_deg: 45.0}   # 3: slight
      - {significant_wave_height_m: 1.9, peak_period_s: 6.0, direction_deg: 45.0}   # 4: moderate
      - {significant_wave_height_m: 3.25, peak_period_s: 7.8, direction_deg: 45.0}  # 5: rough
      - {significant_wave_height_m: 0.3, peak_period_s: 2.3, direction_deg: 45.0}   # 2: wavelets
      - {significant_wave_height_m: 0.1, peak_period_s: 1.4, direction_deg: 45.0}   # 1: rippled
      - {significant_wave_height_m: 0.0, peak_period_s: 4.0, direction_deg: 45.0}   # 0: calm
  world.wind.mean_mps: {uniform: [[-6.0, -6.0], [6.0, 6.0]]}
  world.wind.turbulence: {choice: [none, auto, light]}
  world.sensors.position_sigma_m: {uniform: [[0.005, 0.01], [0.05, 0.08]]}
  world.sensors.velocity_sigma_mps: {uniform: [0.02, 0.15]}
  initial.usv.position: {uniform: [[-15.0, -15.0], [15.0, 15.0]]}
