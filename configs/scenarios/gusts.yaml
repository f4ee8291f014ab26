# Gusts: 5 m/s mean wind along +x plus MIL-F-8785C "moderate" Dryden turbulence (W₂₀ = 30 kt
# sets the intensities only: σ_w ≈ 1.5 m/s, σ_u ≈ σ_v ≈ 3 m/s near the deck), calm water,
# on the quadrotor + RTK world.
extends: calm_quadrotor_rtk.yaml
world:
  wind:
    mean_mps: [5.0, 0.0]
    turbulence: moderate
