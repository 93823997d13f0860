# Spin jumps over apex heights and turn angles, a grid of independent solves (joblib):
#   python -m srbm -cd sweeps -cn spin_heights -m
defaults:
  - config
  - override hydra/launcher: joblib
  - _self_

hydra:
  searchpath:
    - file://conf
  mode: MULTIRUN
  sweeper:
    params:
      maneuver: spin_jump
      height: 1.0,1.1,1.2,1.3
      yaw: -90,-180
  launcher:
    n_jobs: 2
