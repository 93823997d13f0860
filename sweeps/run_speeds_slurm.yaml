# The running sweep of run_speeds.yaml on a SLURM cluster through submitit, no code change:
#   pip install -e '.[cluster]'     (hydra-submitit-launcher)
#   python -m srbm -cd sweeps -cn run_speeds_slurm -m hydra.launcher.partition=<yours>
# On this machine the same jobs go through submitit with
#   python -m srbm -m maneuver=run speed=0.5,1.0,2.0 hydra/launcher=submitit_local
defaults:
  - config
  - override hydra/launcher: submitit_slurm
  - _self_

hydra:
  searchpath:
    - file://conf
  mode: MULTIRUN
  sweeper:
    params:
      maneuver: run
      speed: 0.5,1.0,1.5,2.0,2.5,3.0
  launcher:
    timeout_min: 30
    cpus_per_task: 1
    tasks_per_node: 1
    mem_gb: 4
    nodes: 1
    array_parallelism: 32
    setup:
      - export OMP_NUM_THREADS=1
