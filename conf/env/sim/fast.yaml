# The fast setting for training, chosen by measurement (docs/benchmarks.md): Newton at 1.25 ms
# (800 Hz, 20 PD substeps per 40 Hz policy step), 2.4x the paper setting's policy steps/s in
# the env; the same state and actions diverge from the paper's setting by ~1.3 mm / 0.25 deg
# after 0.5 s (python -m srbm.bench.sim_fidelity). PGS and Newton give the same trajectories
# at one timestep (MuJoCo's soft constraints have one solution); Newton is the faster.
# Judge a policy on the paper's setting with env/sim=paper at task=eval.
# The rest (50 iterations and line-search iterations, tolerance, Euler, divergence threshold)
# are the schema's defaults (srbm/env/schema.py, SimConfig).
solver: Newton
timestep: 0.00125
