# Everything at once: sea state 3 + 5 m/s mean wind with Dryden intensities derived from it
# (turbulence: auto, W₂₀ = 5 m/s) + RTK noise through the Kalman filter + the paper's 2.5 s
# communication break 4 s in, on the quadrotor plant.
extends: sea_state_3.yaml
world:
  wind:
    mean_mps: [5.0, 0.0]
    turbulence: auto
comms:
  dropouts:
    - {start_s: 4.0, duration_s: 2.5}
