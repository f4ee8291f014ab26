# Paper defaults: Bereza, Persson, Wahlberg (IFAC 2020) and its reference implementation.
# Every scenario in configs/scenarios/ extends this file and overrides keys one by one.

sample_time: 0.05          # T_s (s), 20 Hz
algorithm: distributed     # centralized | distributed | cascade
horizon: 100               # N (field tests: 100; the cascade's outer horizon: 170)
outer_horizon: 170         # N of the cascade's outer problems (null: horizon)
inner_horizon: 60          # N_in of the cascade's inner problems
outer_period: 5            # c: outer problems solved every c steps
duration_s: 40.0           # longest simulated time (s)
landing_tolerance_m: 0.05  # landed: height above deck ≤ this while d < d_l
seed: 0
plan_relaxation: 1.0       # α: x̂ ← α·x̂_new + (1 − α)·x̂_prev; 1 = the paper (replace)

uav:
  drag: [0.1, 0.1]         # k_dx, k_dy (1/s)
  max_acceleration: 5.0    # |a*| (m/s²), hard
  max_speed: 5.0           # |v| (m/s), soft
  vertical:
    tau_w: 0.4             # τ_w (s)
    k_w: 1.0
    speed_bounds: [-1.0, 1.0]   # w and w_cmd (m/s)
    k_l: 0.2               # touchdown: −w ≤ k_l·h − w_min_land
    w_min_land: -0.3       # descent at touchdown ≤ 0.3 m/s

usv:
  drag: [0.5, 0.5]
  max_acceleration: 3.0
  max_speed: 3.0
  desired_velocity: null   # [vx, vy] for the secondary objective m_b, or null (off)
  desired_velocity_weight: 1000.0

cost:
  position_weight: 1.0     # Q = diag(q, q, 0, 0) on x_h − x_b; terminal P = Q
  input_weight: 0.1        # R = r·I
  height_weight: 1.0       # Q_v = diag(q_h, 0), gated by b[k]
  vertical_input_weight: 0.1   # R_v
  slack_weight: 1000.0     # velocity-bound slacks (linear, exact penalty)
  safety_slack_weight: 1000.0  # safety-region and touchdown slacks (exact penalty)
  slack_quadratic_weight: 1000.0  # conditions the QPs: 6x fewer OSQP iterations in (2)

inner:                     # cascade inner problems (4): diag(Q_in), diag(R_in)
  h: {state_weights: [10.0, 10.0, 1.0, 1.0], input_weights: [0.1, 0.1]}
  b: {state_weights: [10.0, 10.0, 1.0, 1.0], input_weights: [0.1, 0.1]}
  v: {state_weights: [10.0, 1.0], input_weights: [0.1]}

safety:                    # Fig. 2 (field values)
  h_s: 4.0
  d_s: 2.0
  d_l: 1.0
  backoff_m: 0.1           # planned margin inside the region d ≥ d_l (not in the paper)
  stale_guard_s: null      # UAV holds at h_s after this long without USV messages (null: off)

solver:                    # OSQP
  eps_abs: 0.001
  eps_rel: 0.001
  max_iter: 4000
  rho: 0.1
  adaptive_rho: true
  polish: false
  warm_start: true
  check_termination: 5
  shift_warm_start: true   # warm start from the previous plan moved by the steps elapsed

initial:                   # reference start
  uav: {position: [0.0, 0.0, 7.0], velocity: [0.0, 0.0, 0.0]}
  usv: {position: [-6.0, 6.0], velocity: [0.0, 0.0]}

comms:
  dropouts: []             # list of {start_s, duration_s}
  loss_probability: 0.0
  delay_steps: 0
