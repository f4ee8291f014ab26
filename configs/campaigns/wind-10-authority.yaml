# wind-10.yaml's cell (mean wind 9–11 m/s from every direction, moderate turbulence, the
# disturbance estimate on) on fresh draws (seed 2032), every draw flown with the MPC's
# horizontal acceleration bound uav.max_acceleration 5 (the paper's) and 6 m/s² (still inside
# the quadrotor's tilt limit, g·tan 0.6 = 6.7 m/s² per axis): gusts of 15–20 m/s need 4–6 m/s²
# to hold position, and on wind-10's draws the worst cascade touchdowns were saturated ones.
# Run: dmpc-codegen campaign run configs/campaigns/wind-10-authority.yaml --out runs/wind-10-authority --workers 1
base: ../scenarios/wind_quadrotor_rtk.yaml
algorithms: [distributed, cascade]
runs: 60
seed: 2032
compare:
  uav.max_acceleration: [5.0, 6.0]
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
