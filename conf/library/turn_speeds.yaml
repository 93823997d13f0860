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
  # Stepping-frequency schedule: the single-stance bounds of run_speeds (sources and shape are
  # cited there), so a turn steps at the cadence of a run at the same speed; with the default
  # objective each stance sits on `min`: a 4-step turn lasts 2.00 s at 0.1 m/s, 1.08 s at 3.5 m/s.
  # The turn's CoM band (Turn.Settings min_height/max_height, ours) keeps every entry feasible
  # for Cassie: without it 30/35 (the ends crouched to 0.33-0.66 m, 3.1-3.5 m/s overloaded the knee).
  durations:   # of the schema's modes, stance_left and stance_right (srbm/config.py, DurationScheduleConfig)
    points:     # [speed m/s, min s, max s]
      - [0.1, 0.500, 0.550]
      - [0.5, 0.408, 0.458]
      - [1.0, 0.354, 0.404]
      - [1.5, 0.321, 0.371]
      - [2.0, 0.296, 0.346]
      - [2.5, 0.278, 0.328]
      - [3.0, 0.275, 0.325]
      - [3.5, 0.270, 0.320]
