# sea-states-at-sea.yaml's draws (seed 2027, same vary and grid: draw i is the same world)
# flown with at_sea_saturated.yaml (at_sea.yaml + landing.saturated_descent). --limit 240
# flies its first 240 runs: draws 0-119, sea states 3 and 4.
# Run: dmpc-codegen campaign run configs/campaigns/sea-states-at-sea-saturated.yaml --out runs/sea-states-at-sea-saturated --workers 2 --limit 240
# Table: python scripts/deck_campaign_table.py runs/sea-states-at-sea-saturated runs/sea-states-calm --paired runs/push-heldout-ss34-p05
base: ../scenarios/at_sea_saturated.yaml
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
