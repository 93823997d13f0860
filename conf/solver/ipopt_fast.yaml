# IPOPT tuned for these problems (issue #13): `python -m srbm solver=ipopt_fast`. Same NLP,
# same MUMPS, same tolerances as conf/solver/ipopt.yaml; what differs, measured with
# `python -m srbm.bench.solve --backends ipopt,ipopt_fast` (docs/benchmarks.md):
#  * MUMPS's fill-reducing ordering AMF instead of its automatic choice: the same
#    iterations, each cheaper (70 % of IPOPT's time is the KKT factorisation);
#  * the adaptive barrier update (quality-function oracle, no fall-back to the monotone
#    mode): fewer iterations on the run and the turns.
# Warm starts (libraries) keep the monotone update at a tiny mu (the adaptive rule would
# raise mu and move the start back into the interior).
defaults:
  - ipopt               # conf/solver/ipopt.yaml; what follows is what differs
  - _self_

ipopt:
  mumps_pivot_order: 2            # AMF (IPOPT's default 7 lets MUMPS choose)
  mu_strategy: adaptive
  adaptive_mu_globalization: never-monotone-mode
  mu_target: 1.0e-7               # end on the central path at mu 1e-7, where a warm start begins:
                                  # run_speeds' 2nd entry 21 -> 3 iterations; costs 2e-7 from ipopt's
warm_start:
  mu_strategy: monotone
