# @package constraints
defaults:
  - /schema/constraints/leg_length@leg_length
  - _self_

leg_length:
  max: ${robot.leg_length_max}
  # Beyond the paper: min = L_min, ‖p_c − p_f‖ ≥ L_min in stance (m), null = off: the shortest
  # CoM-to-foot distance the robot's legs reach (conf/robot/<name>.yaml `limits: leg_length_min`,
  # measured there with the full-body retargeting).
  # ON by default, although not the paper's: on Cassie it changes only turns, which leg_workspace
  # changes anyway. Without it `maneuver=turn speed=2.0` crouches to a 0.20 m leg (Cassie misses
  # the CoM by 32 mm) and the slow entries of library=turn_speeds start with the CoM ~0.09 m above
  # the ground (a turn only asks for end height = start height); `spin_jump height=5.0` crouched
  # to 0.17 m and now has no solution at all. Inactive on run speed=2.0 (shortest leg 0.94 m),
  # spin_jump height=1.2 (0.84 m) and turn_then_turn (0.83 m). Off: constraints.leg_length.min=null.
  # (The turn's own CoM-height band, maneuver.min_height/max_height, now also stops the crouch;
  # this term keeps every other maneuver out of it.)
  min: ${oc.select:robot.limits.leg_length_min,null}   # a robot without `limits:`: off
