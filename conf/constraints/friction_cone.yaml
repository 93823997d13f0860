# @package constraints
defaults:
  - /schema/constraints/friction_cone@friction_cone
  - _self_

friction_cone:
  mu: ${robot.mu}
