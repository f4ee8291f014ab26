# Development runs of the at-sea landing (configs/scenarios/at_sea.yaml): seed 2026, the seed
# the timing was developed on (the campaign, sea-states-at-sea.yaml, flies 2027, held out).
# Sea states 3, 4, 5, then 2 and 1 (where distributed missed: tilted decks on a 1.4 s deck).
# Run: dmpc-codegen campaign run configs/campaigns/sea-states-at-sea-dev.yaml --out runs/at-sea-dev --workers 1
base: ../scenarios/at_sea.yaml
algorithms: [distributed, cascade]
runs: 8
seed: 2026
vary:
  world.sea:
    grid:
      - {significant_wave_height_m: 0.9, peak_period_s: 4.0, direction_deg: 45.0}   # 3: slight
      - {significant_wave_height_m: 1.9, peak_period_s: 6.0, direction_deg: 45.0}   # 4: moderate
      - {significant_wave_height_m: 3.25, peak_period_s: 7.8, direction_deg: 45.0}  # 5: rough
      - {significant_wave_height_m: 0.3, peak_period_s: 2.3, direction_deg: 45.0}   # 2: wavelets
      - {significant_wave_height_m: 0.1, peak_period_s: 1.4, direction_deg: 45.0}   # 1: rippled
  world.wind.mean_mps: {uniform: [[-6.0, -6.0], [6.0, 6.0]]}
  world.wind.turbulence: {choice: [none, auto, light]}
  world.sensors.position_sigma_m: {uniform: [[0.005, 0.01], [0.05, 0.08]]}
  world.sensors.velocity_sigma_mps: {uniform: [0.02, 0.15]}
  initial.usv.position: {uniform: [[-15.0, -15.0], [15.0, 15.0]]}
