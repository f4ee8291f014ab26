# sea_state_3.yaml with problem (2)'s stage-0 state rows relaxed (README: Benchmarks, the
# vertical QP).
extends: ../scenarios/sea_state_3.yaml
solver:
  problems:
    vertical: {relax_initial_rows: true}
