# @package _global_
# 4-step 90° turns from 0.1 to 3.5 m/s (paper fig. 4).
defaults:
  - /schema/library@library
  - _self_
  - override /maneuver: turn

task: library
library:
  name: turn_speeds
  parameter: speed
  start: 0.1
  stop: 3.5
  step: 0.1
