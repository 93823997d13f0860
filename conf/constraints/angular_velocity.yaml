# @package constraints
defaults:
  - /schema/constraints/angular_velocity@angular_velocity
  - _self_

angular_velocity:
  max: ${robot.omega_max}
