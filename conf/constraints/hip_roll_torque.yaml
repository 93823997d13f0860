# @package constraints
# Beyond the paper: |tau_roll| <= max_nm for every stance foot, with tau_roll = (r x R^T F)_x the
# moment of the foot's GRF about its hip-roll axis (body x through the hip; r as in
# leg_workspace). Exact quasi-statically when the whole leg is distal to the hip-roll joint
# (Cassie: hip roll is the first joint), so that joint alone carries this moment (leg inertia
# neglected, as in the verdict's statics). On the H1 the hip yaw comes first and turns the roll
# axis with it (conf/robot/h1.yaml says by how much that matters).
#
# Why: Cassie's `library=spin_heights` entry 1.0 m needed 1.05x the right hip-roll motor's limit
# at push-off (knot 18): to spin -90 deg in the shortest flight the feet push sideways in
# opposite directions (F_y = +-97 N against F_z = 255-267 N, |F_y/F_z| = 0.37) on legs 1.08 m
# deep, and 1.08 m x 97 N ~ 105-116 N m. The foot is nearly under the hip (r_y = -0.04 m), so
# no placement term fixes it; the 1.025 m entry was at 0.98x. Bounding the moment itself
# changes only that entry (13/13 feasible, worst 0.97x), where a looser verdict tolerance would
# accept a pose the motor cannot hold continuously.
#
# max_nm: the robot's hip-roll limit times a margin (conf/robot/<name>.yaml `limits:
# hip_roll_max_nm`, with how it was chosen). The verdict stays the judge.
# ON by default, although not the paper's: it is inactive on every paper maneuver for Cassie
# (largest |tau|: run speed=2.0 36 N m, spin_jump height=1.2 33, turn speed=2.0 56,
# turn_then_turn 86, all below 94), so their solutions are unchanged, and it makes the default
# library spin_heights feasible (13/13). Drop it with ~constraints=hip_roll_torque.
defaults:
  - /schema/constraints/hip_roll_torque@hip_roll_torque
  - _self_

hip_roll_torque:
  hip: ${oc.select:robot.limits.hip,null}               # m, as leg_workspace.hip
  max_nm: ${oc.select:robot.limits.hip_roll_max_nm,null}   # a robot without `limits:`: off
