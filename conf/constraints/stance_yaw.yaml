# @package constraints
# Beyond the paper: a planted foot does not twist on the ground, so while a foot is in stance
# the body's heading stays within max_deg of its heading at that foot's touch-down
# (srbm.to.constraints.StanceYaw; the full-body retargeting keeps a stance foot's heading from
# touch-down the same way). Only the hip-yaw joint turns the body over a planted foot, so
# max_deg is the robot's, within its hip-yaw range (conf/robot/<name>.yaml `limits:
# stance_yaw_deg`; Cassie 18 deg of +-22.5, the joint reading about the body's heading change
# plus 1 deg).
#
# Why: without it, Cassie's spin_jump height=1.0 yaw=180 winds up to -25 deg on planted feet before the
# take-off and turns 30 deg on them after landing. Both hip yaws then sit on their limit for 9
# and 11 knots, and the retargeting, held there, missed the CoM by 3.0 mm on one machine and by
# 5.4 mm (over the 5 mm tolerance) on another. With 18 deg the take-off's hip yaws stay within
# 13.9 deg and the CoM within 1.6 mm. In a wide landing crouch the joint reads more than the turn
# (22.5 deg at 18 deg), so there it still touches its limit. 15 deg keeps the landing off it too,
# but lands the default spin jump (height=1.2) at the edge of the leg's reach: CoM 3.5 mm off at
# touch-down, against 1.0 mm at 18 deg (docs/torque_aware_to.md).
# In the spin jump's constraint set (conf/maneuver/spin_jump.yaml), not the config's: the paper's
# running turns turn the body 27-59 deg within one stance (turn speed=0.5 and 2.0,
# turn_then_turn), so the bound would remake them; there the retargeting's planted foot twists
# (docs/torque_aware_to.md). Add it to any maneuver with +constraints=stance_yaw, or drop it
# from the spin jump with ~constraints.stance_yaw.
defaults:
  - /schema/constraints/stance_yaw@stance_yaw
  - _self_

stance_yaw:
  max_deg: ${oc.select:robot.limits.stance_yaw_deg,null}   # deg, inside the robot's hip-yaw range; a robot without `limits:`: off
