# @package _global_
# -90° spin jumps over CoM apex heights 1.0 -> 1.3 m.
defaults:
  - /schema/library@library
  - _self_
  - override /maneuver: spin_jump

task: library
library:
  name: spin_heights
  parameter: height
  start: 1.0
  stop: 1.3
  step: 0.025
