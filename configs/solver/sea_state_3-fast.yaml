# sea_state_3.yaml with the levers that won this round (README: Benchmarks, the vertical QP's tail):
# problem (2) with relaxed stage-0 rows and a 40-iteration budget with the PIQP fallback, and
# problem (1) checking OSQP's termination every 20 iterations (it stops at 20 in almost every
# closed-loop solve; the checks at 5, 10 and 15 only cost residuals). Opt-in: results change
# within the solvers' tolerance.
extends: sea_state_3-vertical-fallback-40.yaml
solver:
  problems:
    centralized: {check_termination: 20}
