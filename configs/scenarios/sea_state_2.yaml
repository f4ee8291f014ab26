# Sea state 2 (WMO): H_s = 0.3 m, T_p = 2.3 s (wind sea, T_p in [3.6, 5]·√H_s), JONSWAP γ = 3.3,
# waves travelling towards 45° (quartering the boat's +x course), on the quadrotor + RTK world.
extends: calm_quadrotor_rtk.yaml
world:
  sea:
    significant_wave_height_m: 0.3
    peak_period_s: 2.3
    direction_deg: 45.0
