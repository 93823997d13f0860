# Paper fig. 5B: a 3-step -90° turn into a 3-step +90° turn at 2 m/s, composed from config.
# Each segment states only what differs from Turn.Settings (srbm/to/maneuvers/turn.py); both take
# the robot's CoM height band as conf/maneuver/turn.yaml does (ours, conf/robot/<name>.yaml
# `limits:`; Cassie 0.72 <= p_z <= 0.92 m; per segment, e.g. min_height: null to drop it).
defaults:
  - /schema/maneuver/sequence@_here_
  - _self_

name: turn_then_turn
knots: 15
segments:
  - {kind: turn, speed: "${param:speed}", angle: -90.0, steps: 3,
     min_height: "${oc.select:robot.limits.turn_min_height,null}", max_height: "${oc.select:robot.limits.turn_max_height,null}"}
  - {kind: turn, speed: "${param:speed}", angle: 90.0, steps: 3,
     min_height: "${oc.select:robot.limits.turn_min_height,null}", max_height: "${oc.select:robot.limits.turn_max_height,null}"}
