# sea_state_3.yaml with problem (2) in both exact reformulations (see
# nominal-vertical-best.yaml; README: Benchmarks, the vertical QP).
extends: ../scenarios/sea_state_3.yaml
solver:
  problems:
    vertical: {relax_initial_rows: true, height_gate: bounds}
