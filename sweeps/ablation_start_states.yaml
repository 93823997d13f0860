# Start-state and action-centre ablation: the same training from each start-state distribution
# (env.init.mode: reference, the default, after apex's reference-state initialisation; standing,
# the start before issue 9; mixture, half of each) with actions offset from each centre
# (env.pd.centre: standing, the reference's joint angles, or those plus its static support
# torques over kp), all with the same seed, budget and
# hyper-parameters: 9 jobs. Each job writes metrics.csv / checkpoint.pt into
# outputs/multirun/<date>/<time>/<n>_<overrides>/.
#   python -m srbm -cd sweeps -cn ablation_start_states -m
#   python -m srbm -cd sweeps -cn ablation_start_states -m reward=reference_free train.total_frames=2e6
# Jobs run one after the other (each training already uses every core through its collector
# workers); on a SLURM cluster add hydra/launcher=submitit_slurm (pip install -e '.[cluster]').
defaults:
  - config                     # the app's primary config (conf/config.yaml via the search path)
  - _self_

task: train
train:
  total_frames: 10_000_000     # per job

hydra:
  searchpath:
    - file://conf              # relative to the working directory: run from the repo root
  mode: MULTIRUN
  sweeper:
    params:
      env.init.mode: reference,standing,mixture
      env.pd.centre: standing,reference,reference_feedforward
