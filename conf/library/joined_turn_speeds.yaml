# @package _global_
# 6-step +90° turns from running back into running (issue 24), 0.5 -> 3.0 m/s in 0.1 steps (26
# entries), each warm-started from the last. Every entry starts in the running reference's state
# at the left foot's touch-down (phase 0) at its speed and ends in that state turned by +90°, back
# at a left touch-down (conf/maneuver/joined_turn.yaml; the running library is reference.library,
# run_speeds, built first if missing). -90°: joined_turn_right_speeds.
# The range is where Cassie can follow them (measured over 0.1-3.5 m/s): at 0.1-0.3 m/s the
# retargeted CoM misses the SRBM's by 7-10 mm where a stance begins (legs at full reach at running
# height, 0.99 m), at 3.1-3.4 m/s the knee and hip pitch need 1.00-1.30x their torque, and 3.5 m/s
# has no solution.
defaults:
  - /schema/library@library
  - _self_
  - override /maneuver: joined_turn

task: library
library:
  name: joined_turn_speeds
  parameter: speed
  start: 0.5
  stop: 3.0
  step: 0.1
  # Stepping-frequency schedule: run_speeds' single-stance bounds (sources and shape are cited
  # there), so every step of the turn takes the running cadence at its speed; with the default
  # objective each stance sits on `min`.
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
