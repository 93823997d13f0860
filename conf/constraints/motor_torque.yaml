# @package constraints
# Beyond the paper: the motors of a stance leg can hold the foot's GRF quasi-statically,
# |tau_j| <= max_ratio x limit_j with tau = G(r) F (srbm.to.constraints.MotorTorque). G, the
# leg's moment arms at hip-to-foot vector r, is a degree-4 polynomial in r's length and two
# angles, fitted to the exact statics of the full-body model (srbm.fullbody.statics, the
# verdict's own torques) and stored with the robot: conf/robot/leg_torque/<robot>.yaml, made by
# `python -m srbm.fullbody.leg_torque_fit --robot <robot>` (a minute).
#
# Why: the TO knew only F_max per foot, so a converged solution could need more torque than a
# motor has and be refused afterwards by the verdict (Cassie's spin_jump height=1.0 yaw=180: a
# knee at 1.05x; turn_speeds 3.5 m/s at 0.998x). docs/torque_aware_to.md has the measurements.
#
# motors and max_ratio are the robot's (conf/robot/<name>.yaml `limits: torque_motors,
# torque_max_ratio`, with the measurements that chose them): only the motors that bind are
# bounded, since each adds ~10-25 % to a solve (srbm.bench.constraint_cost). Bound all of a
# leg's motors with constraints.motor_torque.motors=null.
# ON by default: it is inactive on Cassie's paper run, spin jump and turn (their knees need at
# most 0.5x), so their solutions are unchanged. Drop it with ~constraints.motor_torque.
defaults:
  - /schema/constraints/motor_torque@motor_torque
  - _self_

motor_torque:
  fit: ${robot.leg_torque}
  max_ratio: ${oc.select:robot.limits.torque_max_ratio,null}   # a robot without `limits:`: off
  motors: ${oc.select:robot.limits.torque_motors,null}   # left-leg names as in the fit (the right leg is mirrored); null: all
