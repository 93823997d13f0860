# @package _global_
# Running library with the timing left to the optimizer (issue 14's option, not the default):
# wide stance bounds [0.2, 0.6] s at every speed and an objective per unit distance, which,
# unlike the paper's integral, does not pull every phase to its lower bound.
# Measured (35/35 converged): stance 0.6 s (bound) at 0.1-0.2 m/s, then a jump to 0.41 s at
# 0.3 m/s, falling almost linearly to the 0.2 s bound from 2.7 m/s on (cycle 1.2 -> 0.82 -> 0.40 s).
# The jump and the bound-riding ends make a poorer reference than run_speeds' schedule.
# No library.durations (the schema's default, null): the maneuver's wide bounds for every entry.
defaults:
  - /schema/library@library
  - _self_
  - override /maneuver: run

task: library
objective:
  term: force_squared_per_distance   # conf/objective/force_squared_per_distance.yaml
maneuver:
  stance_duration: [0.2, 0.6]
library:
  name: run_speeds_free_timing
  parameter: speed
  start: 0.1
  stop: 3.5
  step: 0.1
