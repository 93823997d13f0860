# Spin jump (paper §IV-D3): double stance -> flight -> flight -> double stance.
# This file states only what differs from the schema, SpinJump.Settings
# (srbm/to/maneuvers/spin_jump.py): the mode durations, θ_liftoff (liftoff_tol_deg),
# θ_touchdown_i (touchdown_loose_tol_deg), θ_touchdown_F (touchdown_tol_deg), displacement and
# stand_height keep their defaults there.
# Its constraint set adds stance_yaw to the config's (beyond the paper: the body turns over its
# planted feet only as far as the hip-yaw range; conf/constraints/stance_yaw.yaml says why).
defaults:
  - /schema/maneuver/spin_jump@_here_
  - /constraints/stance_yaw
  - _self_

name: spin_jump
height: ${param:height}   # CoM apex p_z(2,N), m (v_z(2,N) = 0)
yaw: ${param:yaw}         # heading change, deg
