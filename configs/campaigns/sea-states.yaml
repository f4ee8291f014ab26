# Landings in the realistic world: sea states 0–5 (WMO; the deck heaves, rolls and pitches at
# the pad), random mean wind with Dryden turbulence, RTK-class sensor noise through the Kalman
# filter, on the quadrotor plant; random geometry, no communication break. The sea state is a
# grid (a full factorial cell each, `runs` draws per cell); every algorithm flies the same draws,
# each with the pad's motion ignored (landing.deck: fixed, the paper's) and predicted: a paired
# factor (same draw values, seed and world streams), reported with McNemar between the two.
# H_s and T_p per sea state as in configs/scenarios/sea_state_*.yaml (wind sea, T_p ≈ 4.3 √H_s;
# sea state 5: H_s 3.25 m, T_p 7.8 s, λ_p = 95 m, far inside the H_s ≤ λ_p/7 bound).
# Run: dmpc-codegen campaign run configs/campaigns/sea-states.yaml --out runs/sea-states
base: ../scenarios/sea_deck_sensed.yaml   # calm_quadrotor_rtk + 30 s of deck history (fixed: identical)
algorithms: [centralized, distributed, cascade]
runs: 60
seed: 2026
compare:
  landing.deck: [fixed, predicted]
vary:
  world.sea:
    grid:
      - {significant_wave_height_m: 0.0, peak_period_s: 4.0, direction_deg: 45.0}   # 0: calm
      - {significant_wave_height_m: 0.1, peak_period_s: 1.4, direction_deg: 45.0}   # 1: rippled
      - {significant_wave_height_m: 0.3, peak_period_s: 2.3, direction_deg: 45.0}   # 2: wavelets
      - {significant_wave_height_m: 0.9, peak_period_s: 4.0, direction_deg: 45.0}   # 3: slight
      - {significant_wave_height_m: 1.9, peak_period_s: 6.0, direction_deg: 45.0}   # 4: moderate
      - {significant_wave_height_m: 3.25, peak_period_s: 7.8, direction_deg: 45.0}  # 5: rough
  world.wind.mean_mps: {uniform: [[-6.0, -6.0], [6.0, 6.0]]}
  world.wind.turbulence: {choice: [none, auto, light]}
  world.sensors.position_sigma_m: {uniform: [[0.005, 0.01], [0.05, 0.08]]}
  world.sensors.velocity_sigma_mps: {uniform: [0.02, 0.15]}
  initial.usv.position: {uniform: [[-15.0, -15.0], [15.0, 15.0]]}
