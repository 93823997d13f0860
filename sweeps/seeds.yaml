# The same training over several seeds (one job per seed, the same budget):
#   python -m srbm -cd sweeps -cn seeds -m                          # reference-based reward
#   python -m srbm -cd sweeps -cn seeds -m reward=reference,reference_free
# For the paper's comparison with its fig. 7 and steps-to-stable numbers in one command, see
# task=compare (docs/experiment.md). Jobs run one after the other (each training uses every
# core); on a SLURM cluster add hydra/launcher=submitit_slurm.
defaults:
  - config
  - _self_

task: train
train:
  total_frames: 10_000_000     # per job

hydra:
  searchpath:
    - file://conf
  mode: MULTIRUN
  sweeper:
    params:
      seed: 0,1,2,3,4
