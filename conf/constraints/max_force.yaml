# @package constraints
defaults:
  - /schema/constraints/max_force@max_force
  - _self_

max_force:
  max: ${robot.force_max}
