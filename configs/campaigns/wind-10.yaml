# The issue's accuracy cell, measured on its own: mean wind 9–11 m/s from every direction with
# moderate Dryden turbulence, the disturbance estimate on, otherwise wind.yaml's world (current
# 0–1 m/s from every direction, sea states 0–3 equally likely, RTK-class noise, random
# geometry, the quadrotor plant). wind.yaml met this cell by chance: 13 of its 300 draws.
# Run: dmpc-codegen campaign run configs/campaigns/wind-10.yaml --out runs/wind-10 --workers 1
base: ../scenarios/wind_quadrotor_rtk.yaml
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
