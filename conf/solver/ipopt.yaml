# IPOPT + MUMPS (the default). backend ipopt and expand (SX expansion) are the schema's
# defaults (srbm/config.py, SolverConfig).
defaults:
  - /schema/solver@_here_
  - _self_

ipopt:
  linear_solver: mumps
  tol: 1.0e-6
  constr_viol_tol: 1.0e-9
  acceptable_tol: 1.0e-5
  acceptable_constr_viol_tol: 1.0e-8
  max_iter: 3000
  print_level: 0
  sb: "yes"
# warm-started solves (library sweeps) add the schema's warm_start options (srbm/config.py,
# SolverConfig): keep the start point where it is
