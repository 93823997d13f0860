# Dynamic turn (paper §IV-D2): heading incremented by angle/steps per single stance.
# This file states only what differs from the schema, Turn.Settings (srbm/to/maneuvers/turn.py):
# stance_duration, start_tol_deg, turn_tol_deg (θ_turn) keep their defaults there.
# Ours, beyond the paper: min_height <= p_z <= max_height at every knot, the robot's CoM band
# (conf/robot/<name>.yaml `limits: turn_min_height, turn_max_height`; Cassie 0.72-0.92 m). The
# paper asks only end height = start height, so ∫|F|² crouched Cassie's turn ends to 0.33 m;
# reasons and measurements with the robot's numbers. Off: maneuver.min_height=null maneuver.max_height=null.
defaults:
  - /schema/maneuver/turn@_here_
  - _self_

name: turn
speed: ${param:speed}   # m/s at the first and last knot
angle: ${param:angle}   # total heading change, deg (+ = left)
steps: ${param:steps}   # single stances
min_height: ${oc.select:robot.limits.turn_min_height,null}   # m; a robot without `limits:`: off
max_height: ${oc.select:robot.limits.turn_max_height,null}
