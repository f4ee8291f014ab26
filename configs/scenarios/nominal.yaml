# Field-test setting (paper Sect. 4): reference start, the USV in constant motion (m_b on),
# N = 100 for Algorithms 1 and 2; cascade outer N = 170, inner N_in = 60, c = 5.
extends: ../paper.yaml
algorithm: distributed
horizon: 100
outer_horizon: 170
inner_horizon: 60
outer_period: 5
duration_s: 40.0
usv:
  desired_velocity: [1.0, 0.0]
