# A small paired measurement of landing.deck: fixed vs predicted (sea-states.yaml reduced):
# sea states 2-4, 4 draws each, distributed and cascade, every draw flown with both. Small:
# an estimate of the effect, not the ≥ 60-draw table the targets ask for.
# Run: dmpc-codegen campaign run configs/campaigns/sea-states-deck-small.yaml --out runs/deck-small --workers 2
base: ../scenarios/sea_deck_sensed.yaml
algorithms: [distributed, cascade]
runs: 4
seed: 2026
compare:
  landing.deck: [fixed, predicted]
vary:
  world.sea:
    grid:
      - {significant_wave_height_m: 0.3, peak_period_s: 2.3, direction_deg: 45.0}   # 2: wavelets
      - {significant_wave_height_m: 0.9, peak_period_s: 4.0, direction_deg: 45.0}   # 3: slight
      - {significant_wave_height_m: 1.9, peak_period_s: 6.0, direction_deg: 45.0}   # 4: moderate
  world.wind.mean_mps: {uniform: [[-6.0, -6.0], [6.0, 6.0]]}
  world.wind.turbulence: {choice: [none, auto, light]}
  world.sensors.position_sigma_m: {uniform: [[0.005, 0.01], [0.05, 0.08]]}
  world.sensors.velocity_sigma_mps: {uniform: [0.02, 0.15]}
  initial.usv.position: {uniform: [[-15.0, -15.0], [15.0, 15.0]]}
