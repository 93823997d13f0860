defaults:
  - /schema/solver@_here_
  - _self_

expand: true          # SX expansion: ~2.4x faster than MX function evaluation here
ipopt:
  linear_solver: mumps
  tol: 1.0e-6
  constr_viol_tol: 1.0e-9
  acceptable_tol: 1.0e-5
  acceptable_constr_viol_tol: 1.0e-8
  max_iter: 3000
  print_level: 0
  sb: "yes"
warm_start:           # added for warm-started solves (library sweeps): keep the start point
  warm_start_init_point: "yes"
  mu_init: 1.0e-7                 # defaults (0.1, push 0.01) throw the warm start away
  warm_start_bound_push: 1.0e-9
  warm_start_bound_frac: 1.0e-9
  warm_start_slack_bound_push: 1.0e-9
  warm_start_slack_bound_frac: 1.0e-9
  warm_start_mult_bound_push: 1.0e-9
