# @package constraints
# Beyond the paper: the motors of a stance leg can hold the foot's GRF quasi-statically,
# |tau_j| <= max_ratio x limit_j with tau = G(r) F (srbm.to.constraints.MotorTorque). G, the
# leg's moment arms at hip-to-foot vector r, is a degree-4 polynomial in r's length and two
# angles, fitted to the exact statics of the full-body model (srbm.fullbody.statics, the
# verdict's own torques) and stored with the robot: conf/robot/leg_torque/cassie.yaml, made by
# `python -m srbm.fullbody.leg_torque_fit` (a minute).
#
# Why: the TO knew only F_max per foot, so a converged solution could need more torque than a
# motor has and be refused afterwards by the verdict (spin_jump height=1.0 yaw=180: a knee at
# 1.05x; turn_speeds 3.5 m/s at 0.998x). docs/torque_aware_to.md has the measurements.
#
# motors: the knee only, by default. Over every entry of run_speeds, turn_speeds and
# spin_heights the other motors stay <= 0.69x (hip pitch), 0.45x (hip yaw) and 0.37x (foot),
# except hip roll, which has its own exact term (hip_roll_torque). Each bounded motor adds
# ~10-25 % to a solve (srbm.bench.constraint_cost), so only the one that binds is on. Bound all
# five with motors=null.
# max_ratio 0.85: the fit itself is within 2.6 % of the knee's limit at a 1 kN foot force on
# unseen poses inside the TO's stance region (4.9 % over the whole sampled region: the fit
# file's `accuracy`). The larger error is the term's hip, fixed relative to the CoM, while the
# real whole-body CoM moves with both legs: on the libraries' stance knots the exact knee torque
# exceeds the term's by up to 0.4 % of the limit in running, 2 % in spin jumps and 10 % in the
# turns (wide, crossing feet). 0.85 keeps every library entry's verdict <= 0.95.
# ON by default: it is inactive on the paper's run, spin jump and turn (their knees need at most
# 0.5x), so their solutions are unchanged. Drop it with ~constraints.motor_torque.
defaults:
  - /schema/constraints/motor_torque@motor_torque
  - _self_

motor_torque:
  fit: ${robot.leg_torque}
  max_ratio: 0.86
  motors: [left-knee]   # left-leg names as in the fit (the right leg is mirrored); null: all five
