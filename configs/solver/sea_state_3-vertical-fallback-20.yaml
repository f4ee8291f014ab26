# sea_state_3.yaml with problem (2)'s stage-0 state rows relaxed and an iteration budget: where OSQP
# has not converged after 20 ADMM iterations, PIQP solves the same θ (README: Benchmarks, the
# vertical QP's tail).
extends: ../scenarios/sea_state_3.yaml
solver:
  problems:
    vertical:
      relax_initial_rows: true
      max_iter: 20
      fallback: piqp
      duality_gap_eps: 1.0e-3
      piqp_kkt_solver: sparse_ldlt
