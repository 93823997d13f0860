# @package _global_
# Joined speed changes into one running speed (issues 23 and 24): every entry starts in the
# running reference's state at the left foot's touch-down at its speed, 0.5 -> 3.0 m/s in 0.1
# steps (26 entries), each warm-started from the last, and ends 4 single stances later in the
# state at the same touch-down at `end_speed` (conf/maneuver/joined_speed_change.yaml; the
# running library is reference.library, run_speeds, built first if missing). One library per end
# speed; the environment's speed commands read them (env.command.transitions):
#   python -m srbm -m library=speed_changes end_speed=0.5,1.0,1.5,2.0,2.5,3.0
# The range is the joined turns'. Measured (every stance at its lower bound, 0.25 s): 3.0 -> 0.5
# and 0.5 -> 3.0 m/s in 4 stances (1.0 s) are feasible on the full body at 89 % and 86 % of the
# motor torque; with the running cadence below they take 1.27 s (85 % and 83 %).
defaults:
  - /schema/library@library
  - _self_
  - override /maneuver: joined_speed_change

task: library
end_speed: 0.5
maneuver:
  # each stance at the running cadence of the speed it passes (JoinedSpeedChange.Settings.cadence):
  # run_speeds' stepping-frequency schedule (conf/library/run_speeds.yaml says where it comes from)
  cadence:   # [speed m/s, min s, max s]
    - [0.1, 0.500, 0.550]
    - [0.5, 0.408, 0.458]
    - [1.0, 0.354, 0.404]
    - [1.5, 0.321, 0.371]
    - [2.0, 0.296, 0.346]
    - [2.5, 0.278, 0.328]
    - [3.0, 0.275, 0.325]
    - [3.5, 0.270, 0.320]
library:
  name: speed_change_to_${end_speed}
  parameter: speed
  start: 0.5
  stop: 3.0
  step: 0.1
