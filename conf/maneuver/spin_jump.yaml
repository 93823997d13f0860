# Spin jump (paper §IV-D3): double stance -> flight -> flight -> double stance.
defaults:
  - /schema/maneuver/spin_jump@_here_
  - _self_

name: spin_jump
knots: 20
height: ${param:height,1.2}   # CoM apex p_z(2,N), m (v_z(2,N) = 0)
yaw: ${param:yaw,-90.0}       # heading change, deg
displacement: [0.0, 0.0]      # CoM displacement start -> end, m (start heading frame)
liftoff_duration: [0.2, 1.2]
flight_duration: [0.05, 1.0]
touchdown_duration: [0.2, 1.2]
liftoff_tol_deg: 10.0         # θ_liftoff
touchdown_loose_tol_deg: 30.0 # θ_touchdown_i (loose, at touchdown)
touchdown_tol_deg: 2.0        # θ_touchdown_F (tight, at the end)
stand_height: null            # null: robot.com_height
