# The Unitree H1 (../shared/models/h1/, Unitree's MuJoCo model, BSD-3; read its NOTICE.md) as a
# single rigid body, plus its full-body description. Mass, inertia and CoM height:
# `python -m srbm.robot_model h1` reads them off the model in its `home` keyframe (the robot's
# subtree: the model's parked `not_use_body` excluded); tests/test_robot_params.py checks them.
# Schema: srbm/config.py RobotConfig, srbm/robot_model.py RobotModel.
defaults:
  - /schema/robot@_here_
  - leg_torque: h1         # moment arms of the legs' statics, generated from the model (its header says how)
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

# Beyond the paper: the H1's numbers for leg_length.min, leg_workspace, hip_roll_torque,
# motor_torque, stance_yaw and the turn's CoM band (schema: srbm/config.py RobotLimits), measured
# as Cassie's were (conf/robot/cassie.yaml): the retargeting's IK (srbm.fullbody, mink, h1.xml,
# torso and arms frozen at `home`), pelvis upright, the other foot 0.8 m below its hip, one stance
# foot swept over body-frame offsets from the hip, each sweep continued outward from a reachable
# pose; "reachable" = CoM and stance-foot residuals <= 1 mm with every joint in range.
# tests/test_h1_limits.py checks them against the model.
limits:
  # L_min, m (CoM-to-foot): with the foot below the hip the IK reaches 0.657 m (hip-to-foot depth
  # 0.51; the ankle, -0.87 rad, stops a deeper crouch with the pelvis upright), 0.654 m with the
  # foot 20 deg ahead; 0.70 leaves 0.04 m. A foot 20 deg behind the hip reaches only 0.85 m (ankle)
  leg_length_min: 0.70
  # the left hip-roll joint from the whole-body CoM, pelvis frame, `home`: measured left
  # (0.0114, 0.0865, -0.1408), right (0.0114, -0.0885, -0.1408) (the CoM sits 1 mm right of the
  # midline); their mean. Below the CoM (heavy torso and arms; Cassie's is 0.128 above), and the
  # hip pitch joint, from which the leg hangs, is 0.115 m further out (y 0.202). The hip yaw
  # comes first in the chain (Cassie: roll first)
  hip: [0.0114, 0.0875, -0.1408]
  # lateral angle atan(s r_y / d), reachable (deg) at depths d 0.55 / 0.65 / 0.75 m and fore-aft
  # angles -15 / 0 / +15 deg: 0.55: [-12, 33], [-16, 36] ahead (behind: the ankle, below);
  # 0.65: [-16, 34], [-14, 32], [-19, 36]; 0.75: [-19, 27], [-15, 30], [-22, 27]. The hip roll's
  # +-0.43 rad (24.6 deg) plus the 0.115 m step out to the hip pitch joint. Deeper (0.82 m) the
  # nearly straight leg reaches -11..+12 deg at +-15 deg fore-aft, where leg_length.max (0.97)
  # already admits at most ~4 deg outward. Bounds 11 / 25 deg: >= 1 deg / 2 deg margin
  outward_deg: 25.0
  inward_deg: 11.0
  # forward reach, largest r_x (m) at depth d, lateral angle -12 / 0 / +25 deg: 0.55: 0.62 / 0.63 /
  # 0.58; 0.60: 0.58 / 0.59 / 0.53; 0.65: 0.53 / 0.55 / 0.47; 0.70: 0.47 / 0.49 / 0.39; 0.75:
  # 0.39 / 0.43 / 0.27; 0.80: 0.28 / 0.33 / -. Unlike Cassie's, the crouched leg reaches far
  # forward (hip pitch to -3.14 rad): the reach shrinks with depth, where the leg's length binds.
  # The line 0.65 d stays below every value that leg_length.max (0.97) does not already bound
  # (deeper than ~0.7 m, or 25 deg out). With 0.5 d the term bound run speed=3.5 (the foot 0.42 m
  # ahead at 0.67 m depth) and the retargeted foot then missed by 10.1 mm (run_speeds 34/35
  # feasible; 35/35 with 0.65). 500 random offsets admitted by this term, leg_length (0.70..0.97)
  # and leg_cone: 425 reachable to 1 mm, 495 to 5 mm (the verdict's tolerance); the misses are
  # feet 0.37-0.60 m behind a crouched hip, with the ankle at its limit: the term has no rear row
  forward_slope: 0.65
  forward_depth: 0.0
  # hip_roll_torque: 200 N m (h1.xml's hip roll, the verdict's limit) x 0.836, Cassie's margin.
  # The H1's roll axis turns with the hip yaw before it, so the term (roll about body x) is
  # approximate there too: the exact torque exceeded the term's by up to 5-8 % of the limit on
  # spin jumps of 1.1-1.4 m and 10 % on spin_jump height=1.0 yaw=180 (whose exact peak, 0.79x,
  # stayed below the limit)
  hip_roll_max_nm: 167.0
  # motor_torque: the knee. Without the term spin_jump height=1.0 yaw=180 converges and is refused
  # (knee 1.27x, hip pitch 1.10x); with the knee bounded it is feasible (knee 0.88x, hip pitch
  # 0.52x). Over run_speeds the peaks are hip pitch 0.78x (3.5 m/s), knee 0.52x, ankle 0.18x,
  # hip roll 0.11x, hip yaw 0.05x; spin_jump yaw=180 at 1.4 m: hip pitch 0.89x, knee 0.80x. The
  # fit (conf/robot/leg_torque/h1.yaml) inside the TO's stance region, 1 kN in the worst
  # direction, as a share of the limit: knee 2.5 %, hip yaw 2.2 %, hip pitch 3.9 %, hip roll
  # 7.8 %, ankle 8.6 % (176 unseen poses)
  torque_motors: [left_knee_joint]
  torque_max_ratio: 0.86
  # stance_yaw: hip yaw +-0.43 rad (24.6 deg), less Cassie's 4.5 deg margin. spin_jump height=1.2:
  # feasible at 18 and 20 deg (joint margin 0.086 / 0.076 rad)
  stance_yaw_deg: 20.0
  # the turn's CoM band: Cassie's, checked on the H1 (its run_speeds CoM heights 0.84-0.97 m):
  # turn speed=0.5 / 2.0 / 3.0 / 3.5 feasible with it; without it speed=3.0 is refused (hip
  # pitch 1.04x) and the turns crouch to L_min
  turn_min_height: 0.72
  turn_max_height: 0.92
  # the leg-torque fit's sampling (conf/robot/leg_torque/h1.yaml): CoM-to-foot 0.70..0.97 m with
  # the hip 0.141 m below the CoM, i.e. hip-to-foot ~0.56..0.84 (the straight leg reaches 0.88);
  # leg_cone 40 deg; leg_workspace's -11..+25 deg sideways; the other leg 0.8 m below its hip;
  # each pose from the standing pose (chained from its neighbour the IK got stuck)
  torque_fit: {length: [0.50, 0.90], pitch: [-50.0, 55.0], roll: [-14.0, 28.0], grid: [16, 22, 9],
               other_foot: [depth=0.8], chain: false}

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
  init_noise_joints: [left_hip_yaw_joint, left_hip_roll_joint, left_hip_pitch_joint,    # start states' joint noise
                      right_hip_yaw_joint, right_hip_roll_joint, right_hip_pitch_joint]   # (env.init.joint_noise)
  pd:                                 # the joint PD loop the actions drive, per leg (hip yaw, hip roll, hip pitch, knee, ankle), mirrored
    kp: [200.0, 200.0, 200.0, 300.0, 40.0]    # N m / rad (Unitree's H1 gains, unitree_rl_gym)
    kd: [5.0, 5.0, 5.0, 6.0, 2.0]             # N m s / rad
    action_scale: [0.4, 0.4, 1.0, 1.0, 0.5]   # rad of set-point offset per unit action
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
