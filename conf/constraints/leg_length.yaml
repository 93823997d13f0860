# @package constraints
defaults:
  - /schema/constraints/leg_length@leg_length
  - _self_

leg_length:
  max: ${robot.leg_length_max}
