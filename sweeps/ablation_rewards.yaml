# Reward-term ablation of the reference-based reward (paper §V): one training with the full
# reward and one per term with that term's weight set to 0 (train.ablate_terms), all with the
# same seed, budget and hyper-parameters. Each job writes metrics.csv / checkpoint.pt into
# outputs/multirun/<date>/<time>/<n>_<overrides>/.
#   python -m srbm -cd sweeps -cn ablation_rewards -m
#   python -m srbm -cd sweeps -cn ablation_rewards -m train.total_frames=2e7 seed=1
# Jobs run one after the other (each training already uses every core through its collector
# workers); on a SLURM cluster add hydra/launcher=submitit_slurm (pip install -e '.[cluster]').
defaults:
  - config                     # the app's primary config (conf/config.yaml via the search path)
  - _self_

task: train
train:
  total_frames: 10_000_000     # per job
# The reward divides by the sum of the active |weights| (reward.normalize, the default), so every
# job's reward stays in [0, 1]: dropping a term scales the others up by 2.45 / (2.45 - |w|). That
# keeps the return's range, and with it the critic's targets, the same across jobs. For each
# remaining term's absolute scale unchanged instead, add reward.normalize=false (the full-reward
# job's reward then reaches 2.45, not 1).
reward:
  normalize: true

hydra:
  searchpath:
    - file://conf              # relative to the working directory: run from the repo root
  mode: MULTIRUN
  sweeper:
    params:
      reward: reference
      train.ablate_terms: "[],[orientation],[velocity_x],[velocity_y],[velocity_z],[angular_momentum],[foot_x],[foot_y],[clock],[foot_orientation],[foot_height],[lateral_drift],[hip_roll],[hip_yaw]"
