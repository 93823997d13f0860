# @package _global_
# -90° turns from running back into running: joined_turn_speeds (its comments say what and why)
# turned the other way. Solved, not mirrored, and led like it by the inside foot: the right one,
# from the running cycle's right touch-down (phase 0.5) back to a right touch-down. Led by the
# outside (left) foot from phase 0 the 4-step -90° turn was feasible only to 1.8 m/s (measured;
# the inside-led +90° one to 2.1 m/s).
defaults:
  - joined_turn_speeds
  - _self_

maneuver:
  angle: -90.0   # deg (+ = left)
  lead: right
library:
  name: joined_turn_right_speeds
