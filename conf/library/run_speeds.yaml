# @package _global_
# Running library, 0.1 -> 3.5 m/s in 0.1 steps (35 entries), each warm-started from the last.
defaults:
  - /schema/library@library
  - _self_
  - override /maneuver: run

task: library
library:
  name: run_speeds
  parameter: speed
  start: 0.1
  stop: 3.5
  step: 0.1
