# @package constraints
# Beyond the paper: |tau_roll| <= max_nm for every stance foot, with tau_roll = (r x R^T F)_x the
# moment of the foot's GRF about its hip-roll axis (body x through the hip; r as in
# leg_workspace). Exact quasi-statically: the whole leg is distal to the hip-roll joint, so
# that joint alone carries this moment (leg inertia neglected, as in the verdict's statics).
#
# Why: `library=spin_heights` entry 1.0 m needed 1.05x the right hip-roll motor's limit at
# push-off (knot 18): to spin -90 deg in the shortest flight the feet push sideways in
# opposite directions (F_y = +-97 N against F_z = 255-267 N, |F_y/F_z| = 0.37) on legs 1.08 m
# deep, and 1.08 m x 97 N ~ 105-116 N m. The foot is nearly under the hip (r_y = -0.04 m), so
# no placement term fixes it; the 1.025 m entry was at 0.98x. Bounding the moment itself
# changes only that entry (13/13 feasible, worst 0.97x), where a looser verdict tolerance would
# accept a pose the motor cannot hold continuously.
#
# max_nm: gear 25 x ctrlrange 4.5 = 112.5 N m (cassie.xml, the verdict's limit), times 0.836
# (94 N m; 0.95x until issue 26). The term's hip is fixed relative to the CoM, but the
# whole-body CoM moves in the pelvis frame with the legs: on the libraries' stance knots the
# exact moment about the retargeted joint exceeds the term's by up to 2.9 % of the limit in the
# spin jumps and 12.4 % in the fast turns (feet far apart: turn_speeds 3.5 m/s measured 0.997x
# with 0.95). 0.836 keeps every entry of run_speeds, turn_speeds and spin_heights <= 0.95x
# (docs/torque_aware_to.md). The verdict stays the judge.
# ON by default, although not the paper's: it is inactive on every paper maneuver (largest |tau|:
# run speed=2.0 36 N m, spin_jump height=1.2 33, turn speed=2.0 56, turn_then_turn 86, all
# below 94), so their solutions are unchanged, and it makes the default library spin_heights feasible (13/13).
# Drop it with ~constraints=hip_roll_torque.
defaults:
  - /schema/constraints/hip_roll_torque@hip_roll_torque
  - _self_

hip_roll_torque:
  hip: [0.039, 0.135, 0.128]   # m, as leg_workspace.hip
  max_nm: 94.0                 # 0.836 x 25 x 4.5 N m (see above)
