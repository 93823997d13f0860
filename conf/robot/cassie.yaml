# Cassie as a single rigid body (paper §III) plus the limits of the transferability
# constraints (§IV-C). Mass and inertia: `python -m srbm.robot_model` reads them off the
# MuJoCo model (../shared/models/cassie/cassie.xml, the simulator's standing pose); the test
# tests/test_robot_params.py checks these numbers against that function. Schema (and the one
# default, gravity 9.81 m/s^2): srbm/config.py, RobotConfig.
defaults:
  - /schema/robot@_here_
  - leg_torque: cassie     # moment arms of the legs' statics, generated from the model (its header says how)
  - _self_

mjcf: ${oc.env:SRBM_CASSIE_MJCF,null}   # path to cassie.xml; null -> MuJoCo Menagerie
mass: 33.312              # kg, sum of body masses of cassie.xml
inertia:                  # kg m^2 about the CoM, pelvis frame, standing pose (composite)
  - [2.2325, 0.0, -0.3871]
  - [0.0, 1.8745, 0.0]
  - [-0.3871, 0.0, 0.8640]
# off-sagittal products (|I_xy|, |I_yz| < 1.1e-3) set to 0: the model is left/right symmetric
com_height: 0.8815        # m, CoM height in the simulator's standing pose
leg_length_max: 0.98      # L_max, m: CoM-to-foot; Cassie reaches 0.98-1.0 m (knee and tarsus at their limits at 1.0: measured by srbm.fullbody), 0.83 standing
leg_cone_deg: 40.0        # ψ = cos(40°): largest angle of the leg from the body z axis
mu: 0.6                   # friction coefficient (below the 0.35-1.1 range's middle, conservative)
force_max: 1000.0         # F_max, N per foot (about 3 body weights)
yank_max: 15000.0         # Ḟ_max, N/s on F_z
omega_max: 6.0            # ω_max, rad/s per body-frame component
delta_min: 0.08           # δ_min, m: foot at least this far to its side of the CoM line

model:                    # the full-body description (schema: srbm/robot_model.py RobotModel): Cassie's parts, named once
  name: cassie
  env_var: SRBM_CASSIE_MJCF          # the model file's path; else ../shared/models/cassie/cassie.xml; else Menagerie
  shared: models/cassie/cassie.xml
  menagerie: agility_cassie
  base_body: cassie-pelvis
  motors: [left-hip-roll, left-hip-yaw, left-hip-pitch, left-knee, left-foot,          # the policy's actions, in order
           right-hip-roll, right-hip-yaw, right-hip-pitch, right-knee, right-foot]
  passive_joints: [left-shin, left-tarsus, right-shin, right-tarsus]                  # observed, not actuated
  spring_joints: [left-shin, left-heel-spring, right-shin, right-heel-spring]         # held at rest by the retargeting
  foot_bodies: [left-foot, right-foot]
  fall_bodies: [cassie-pelvis, left-hip-roll, left-hip-yaw, left-hip-pitch, left-knee, left-shin,      # a fall when
                right-hip-roll, right-hip-yaw, right-hip-pitch, right-knee, right-shin]             # on the floor
  joint_groups:                                                                                     # reward terms' joints
    hip_roll: [left-hip-roll, right-hip-roll]
    hip_yaw: [left-hip-yaw, right-hip-yaw]
  foot_sites: [left-foot-pt, right-foot-pt]
  # the simulator's standing configuration (osudrl/cassie-mujoco-sim qpos_init) for the 35-qpos
  # model: pelvis slide x/y/z + ball quaternion, then 14 joints per leg
  standing_qpos: [0, 0, 1.01, 1, 0, 0, 0,
                  0.0045, 0, 0.4973, 0.9785, -0.0164, 0.01787, -0.2049, -1.1997, 0, 1.4267, 0, -1.5244, 1.5244, -1.5968,
                  -0.0045, 0, 0.4973, 0.9786, 0.00386, -0.01524, -0.2051, -1.1997, 0, 1.4267, 0, -1.5244, 1.5244, -1.5968]
