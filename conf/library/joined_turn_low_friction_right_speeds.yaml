# @package _global_
# -90° turns within a friction cone of mu = 0.3: joined_turn_low_friction_speeds (its comments
# say why) turned the other way, led by the right foot as joined_turn_right_speeds is.
defaults:
  - joined_turn_right_speeds
  - _self_

constraints:
  friction_cone:
    mu: 0.3
maneuver:
  steps: 10
  inner_leg_length_max: 0.97   # m
library:
  name: joined_turn_low_friction_right_speeds
