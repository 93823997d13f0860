# @package constraints
# Beyond the paper: every stance foot inside the reach of the robot's hip, in the body frame
# (srbm.to.constraints.LegWorkspace). r = body-frame vector from the hip-roll joint to the foot,
# depth d = -r_z, s = +1 left / -1 right:
#   s r_y <= tan(outward) d,   -s r_y <= tan(inward) d,   r_x <= forward_slope (d - forward_depth)
#
# The numbers are the robot's own (conf/robot/<name>.yaml `limits:`, schema srbm/config.py
# RobotLimits); its comments say how each was measured with the full-body retargeting (mink IK,
# one stance foot swept over body-frame offsets from the hip, pelvis upright), and
# tests/test_workspace_terms.py checks them against the model.
#
# ON by default, although it is not the paper's: without it `maneuver=turn speed=2.0` and
# `maneuver=turn_then_turn` are not feasible for Cassie at all (the SRBM puts the stance foot
# ~25 deg out sideways, past hip roll; hip roll and yaw at their limits, CoM off by 32 / 22.5 mm)
# and the issue asks for the paper's maneuvers to be feasible. It is inactive on Cassie's
# `maneuver=run speed=2.0` and `maneuver=spin_jump height=1.2`: their solutions are unchanged
# (|dp| = 1e-10 with solver.ipopt.tol=1e-10, <= 1.1e-6 at the default tol). Drop it with
# ~constraints=leg_workspace (the paper's constraint set).
defaults:
  - /schema/constraints/leg_workspace@leg_workspace
  - _self_

leg_workspace:
  hip: ${oc.select:robot.limits.hip,null}                # m, left hip-roll joint from the CoM (body frame)
  outward_deg: ${oc.select:robot.limits.outward_deg,null}       # lateral lean away from the midline
  inward_deg: ${oc.select:robot.limits.inward_deg,null}         # toward the midline
  forward_slope: ${oc.select:robot.limits.forward_slope,null}   # m ahead per m of depth beyond forward_depth
  forward_depth: ${oc.select:robot.limits.forward_depth,null}   # m: a foot less deep than this below the hip cannot be ahead of it
