# sea_state_3.yaml with problem (2) alone solved by PIQP, whatever --backend says (README:
# Benchmarks, the vertical QP).
extends: ../scenarios/sea_state_3.yaml
solver:
  problems:
    vertical: {backend: piqp}
