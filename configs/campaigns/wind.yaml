# Landings in wind, current and waves, with and without the offset-free disturbance estimate:
# mean wind 0–12 m/s from every direction (speed and direction each uniform) with Dryden
# turbulence none / light / moderate, a surface current 0–1 m/s from every direction, sea
# states 0–3 equally likely (H_s / T_p as in sea-states.yaml), random RTK-class sensor noise
# through the Kalman filter and random geometry, on the quadrotor plant; the UAV never descends
# on an assumed boat (safety.require_usv_plan, set in the base). Every draw is flown by each
# algorithm with estimation.disturbance off and on: a paired factor (same draw values, same
# seed, same world streams), reported with McNemar between the two.
# Run: dmpc-codegen campaign run configs/campaigns/wind.yaml --out runs/wind --workers 2
base: ../scenarios/wind_quadrotor_rtk.yaml
algorithms: [distributed, cascade]
runs: 300                # draws; each flown by every algorithm with each compared value
seed: 2027
compare:
  estimation.disturbance: ["off", "on"]
vary:
  world.wind.mean_mps: {polar: {speed: [0.0, 12.0], direction_deg: [0.0, 360.0]}}
  world.wind.turbulence: {choice: [none, light, moderate]}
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
