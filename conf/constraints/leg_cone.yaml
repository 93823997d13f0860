# @package constraints
defaults:
  - /schema/constraints/leg_cone@leg_cone
  - _self_

leg_cone:
  max_angle_deg: ${robot.leg_cone_deg}
