# @package constraints
defaults:
  - /schema/constraints/footstep@footstep
  - _self_

footstep:
  delta_min: ${robot.delta_min}
