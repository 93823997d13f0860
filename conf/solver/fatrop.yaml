# FATROP (structure-exploiting interior point, in CasADi 3.8.2) on the stage-wise layout of
# the same NLP: `python -m srbm solver=fatrop`. Options are FATROP's own names. Warm-started
# solves add no options (fatrop_warm_start, schema default {}: FATROP takes a primal start only).
defaults:
  - /schema/solver@_here_
  - _self_

backend: fatrop
fatrop:
  tol: 1.0e-6               # like IPOPT's (FATROP's default is 1e-8)
  constr_viol_tol: 1.0e-9   # FATROP's default 1e-4 is above the converged test (1e-6)
  max_iter: 3000
  print_level: 0
  mu_init: 0.01             # FATROP's default 0.1 stalled (never returned) on a run at 0.5 m/s
                            # and on a run_speeds warm start; 0.01 solved both
