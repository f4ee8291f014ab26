# nominal.yaml with problem (2) in both exact reformulations: stage-0 state rows relaxed and
# b̄ gating by bounds (a KKT matrix independent of θ). The shortest sea-state tail of
# `bench replay` (README: Benchmarks, the vertical QP); opt-in, landings differ within tolerance.
extends: ../scenarios/nominal.yaml
solver:
  problems:
    vertical: {relax_initial_rows: true, height_gate: bounds}
