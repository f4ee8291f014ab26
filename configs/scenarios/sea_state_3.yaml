# Sea state 3 (WMO): H_s = 0.9 m, T_p = 4.0 s (wind sea, T_p in [3.6, 5]·√H_s), JONSWAP γ = 3.3,
# waves travelling towards 45° (quartering the boat's +x course), on the quadrotor + RTK world.
extends: calm_quadrotor_rtk.yaml
world:
  sea:
    significant_wave_height_m: 0.9
    peak_period_s: 4.0
    direction_deg: 45.0
