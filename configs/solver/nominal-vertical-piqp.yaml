# nominal.yaml with problem (2) alone solved by PIQP, whatever --backend says.
extends: ../scenarios/nominal.yaml
solver:
  problems:
    vertical: {backend: piqp}
