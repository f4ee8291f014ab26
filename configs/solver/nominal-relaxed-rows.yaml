# nominal.yaml with problem (2)'s stage-0 state rows relaxed (exact for the plan; README:
# Benchmarks, the vertical QP). Opt-in: the landing differs from the golden run within tolerance.
extends: ../scenarios/nominal.yaml
solver:
  problems:
    vertical: {relax_initial_rows: true}
