# Independent running solves at several speeds, in parallel on this machine (joblib):
#   python -m srbm -cd sweeps -cn run_speeds -m
# Each job: its own output directory and recording (own recording id), one solver thread.
defaults:
  - config                     # the app's primary config (conf/config.yaml via the search path)
  - override hydra/launcher: joblib
  - _self_

maneuver:
  knots: 20

hydra:
  searchpath:
    - file://conf              # relative to the working directory: run from the repo root
  mode: MULTIRUN
  sweeper:
    params:
      maneuver: run
      speed: 0.5,1.0,1.5,2.0,2.5,3.0
  launcher:
    n_jobs: 2                  # one job per core; each job is single-threaded
