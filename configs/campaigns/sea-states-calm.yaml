# The landing-time reference of sea-states-deck.yaml: its draws (same seed, vary and grid in
# the same order: draw i has the same wind, sensors, geometry and run seed) flown in calm water
# with the paper's landing (landing.deck: fixed): the inner grid key sets H_s to 0 in every cell.
# Run: dmpc-codegen campaign run configs/campaigns/sea-states-calm.yaml --out runs/sea-states-calm --workers 2
# Ratio: python scripts/deck_campaign_table.py runs/sea-states-deck runs/sea-states-calm
base: ../scenarios/sea_deck_sensed.yaml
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
  world.sea.significant_wave_height_m: {grid: [0.0]}
  world.wind.mean_mps: {uniform: [[-6.0, -6.0], [6.0, 6.0]]}
  world.wind.turbulence: {choice: [none, auto, light]}
  world.sensors.position_sigma_m: {uniform: [[0.005, 0.01], [0.05, 0.08]]}
  world.sensors.velocity_sigma_mps: {uniform: [0.02, 0.15]}
  initial.usv.position: {uniform: [[-15.0, -15.0], [15.0, 15.0]]}
