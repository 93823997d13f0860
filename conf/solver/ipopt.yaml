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
