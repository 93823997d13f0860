# The Unitree H1 (../shared/models/h1/, Unitree's MuJoCo model, BSD-3; read its NOTICE.md) as a
# single rigid body, plus its full-body description. Mass, inertia and CoM height:
# `python -m srbm.robot_model h1` reads them off the model in its `home` keyframe (the robot's
# subtree: the model's parked `not_use_body` excluded); tests/test_robot_params.py checks them.
# Schema: srbm/config.py RobotConfig, srbm/robot_model.py RobotModel.
defaults:
  - /schema/robot@_here_
  # the paper's constraint set: the beyond-the-paper terms leg_workspace, hip_roll_torque and
  # motor_torque hold Cassie's hip geometry and motor fit, not yet derived for the H1
  - override /constraints@_global_.constraints: [leg_length, leg_cone, friction_cone, max_force, max_yank, angular_velocity, footstep, mode_duration]
  - override /env@_global_.env: h1     # its PD loop (conf/env/h1.yaml)
  - _self_

mjcf: ${oc.env:SRBM_H1_MJCF,null}   # path to h1.xml; null -> ../shared/models/h1/h1.xml (no Menagerie fallback: its H1 names its parts otherwise)
mass: 51.650              # kg, the pelvis subtree of h1.xml (arms and torso included)
inertia:                  # kg m^2 about the CoM, pelvis frame, `home` pose (composite)
  - [6.1832, 0.0, 0.5378]
  - [0.0, 5.4452, 0.0]
  - [0.5378, 0.0, 1.2202]
# off-sagittal products (|I_xy|, |I_yz| < 1.3e-2) set to 0: the model is left/right symmetric
com_height: 0.9466        # m, CoM height in `home` (knees bent 0.8 rad, soles on the ground)
leg_length_max: 0.97      # L_max, m: CoM-to-sole 1.025 with hip, knee and ankle straight, 0.968 in `home`; at 1.00
                          # the retargeted stance foot misses its place by 7-30 mm above 1.8 m/s (library=run_speeds)
leg_cone_deg: 40.0        # ψ: largest angle of the leg from the body z axis
mu: 0.6                   # friction coefficient
force_max: 1500.0         # F_max, N per foot (about 3 body weights)
yank_max: 22500.0         # Ḟ_max, N/s on F_z (Cassie's 15 body weights per second)
omega_max: 6.0            # ω_max, rad/s per body-frame component
delta_min: 0.08           # δ_min, m: foot at least this far to its side of the CoM line

model:
  name: h1
  env_var: SRBM_H1_MJCF
  shared: models/h1/h1.xml
  motors: [left_hip_yaw_joint, left_hip_roll_joint, left_hip_pitch_joint, left_knee_joint, left_ankle_joint,
           right_hip_yaw_joint, right_hip_roll_joint, right_hip_pitch_joint, right_knee_joint, right_ankle_joint]
  foot_bodies: [left_ankle_link, right_ankle_link]
  fall_bodies: [pelvis, left_hip_yaw_link, left_hip_roll_link, left_hip_pitch_link, left_knee_link,   # all but
                right_hip_yaw_link, right_hip_roll_link, right_hip_pitch_link, right_knee_link,       # the feet
                torso_link, left_shoulder_pitch_link, left_shoulder_roll_link, left_shoulder_yaw_link,
                left_elbow_link_ball_hand, right_shoulder_pitch_link, right_shoulder_roll_link,
                right_shoulder_yaw_link, right_elbow_link_ball_hand]
  joint_groups:
    hip_roll: [left_hip_roll_joint, right_hip_roll_joint]
    hip_yaw: [left_hip_yaw_joint, right_hip_yaw_joint]
  foot_sites: [left_foot, right_foot]
  # the SRBM's point feet, on the sole straight below the ankle's pitch axis (the sole's lowest
  # point is 0.070 m below it; a vertical force there loads the 40 N m ankle not at all)
  sites:
    left_foot: {body: left_ankle_link, pos: [0.0, 0.0, -0.070]}
    right_foot: {body: right_ankle_link, pos: [0.0, 0.0, -0.070]}
  standing_key: home
  held_joints: [torso_joint, left_shoulder_pitch_joint, left_shoulder_roll_joint, left_shoulder_yaw_joint,
                left_elbow_joint, right_shoulder_pitch_joint, right_shoulder_roll_joint, right_shoulder_yaw_joint,
                right_elbow_joint]   # the torso and arms, held at `home` (the policy commands the legs)
  held_kp: 100.0
  held_kd: 3.0
