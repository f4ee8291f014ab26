# sea-states.yaml flown by distributed and cascade only (the deck targets are theirs; the
# three algorithms do not fit this 2-core machine's session), each draw with landing.deck fixed
# and predicted. Same vary; seed 2027, not 2026: the timing defaults were chosen on small runs
# of seed 2026 (sea states 3-5), and these draws are held out from them. The grid lists sea
# states 3, 4, 5 first (then 2, 1, 0) so that a run cut short, or a --limit try-out, has the
# cells that decide the targets.
# Run: dmpc-codegen campaign run configs/campaigns/sea-states-deck.yaml --out runs/sea-states-deck --workers 2
# Landing-time reference: sea-states-calm.yaml (the same draws in calm water).
base: ../scenarios/sea_deck_sensed.yaml
algorithms: [distributed, cascade]
runs: 60
seed: 2027
compare:
  landing.deck: [fixed, predicted]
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
