# The wind limit tested: mean wind 10–14 m/s from every direction with moderate Dryden
# turbulence (gusts to ~20 m/s), the disturbance estimate on, otherwise wind.yaml's world.
# Every draw is flown without a limit and with safety.max_wind_mps: 35 (the UAV holds at h_s
# while |d̂_h| / k_d > 35, i.e. |d̂_h| > 3.5 m/s², 70 % of the MPC's 5 m/s² per axis, and until
# it has stayed within it for safety.max_wind_hold_s = 10 s: a lull between gusts does not
# start a descent), a paired factor, so McNemar gives what the limit buys in safety and costs
# in landings.
# Run: dmpc-codegen campaign run configs/campaigns/wind-strong.yaml --out runs/wind-strong --workers 1
base: ../scenarios/wind_quadrotor_rtk.yaml
algorithms: [distributed, cascade]
runs: 60
seed: 2033
compare:
  safety.max_wind_mps: [null, 35.0]
vary:
  estimation.disturbance: {choice: ["on"]}
  safety.max_wind_hold_s: {choice: [10.0]}
  world.wind.mean_mps: {polar: {speed: [10.0, 14.0], direction_deg: [0.0, 360.0]}}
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
