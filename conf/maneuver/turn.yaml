# Dynamic turn (paper §IV-D2): heading incremented by angle/steps per single stance.
defaults:
  - /schema/maneuver/turn@_here_
  - _self_

name: turn
knots: 20
speed: ${param:speed,2.0}   # m/s at the first and last knot
angle: ${param:angle,90.0}  # total heading change, deg (+ = left)
steps: ${param:steps,4}
stance_duration: [0.2, 0.5]
start_tol_deg: 3.0
turn_tol_deg: 3.0           # θ_turn
