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

# Beyond the paper: Cassie's numbers for the terms leg_length.min, leg_workspace, hip_roll_torque,
# motor_torque (conf/constraints/<term>.yaml interpolate them) and the turn's CoM band
# (conf/maneuver/turn.yaml). Schema: srbm/config.py RobotLimits. Measured with the full-body
# retargeting (srbm.fullbody, mink IK, cassie.xml, pelvis upright): one stance foot swept over
# body-frame offsets from the hip, "reachable" = CoM and stance-foot residuals <= 1 mm with every
# joint in range (the verdict allows 5 mm).
limits:
  # L_min, m (CoM-to-foot): the retargeting reaches CoM-to-foot distances down to ~0.40 m with the
  # pelvis upright (1 mm residual); 0.45 m leaves margin for inclined legs
  leg_length_min: 0.45
  # the left hip-roll joint relative to the whole-body CoM in the pelvis frame, standing pose
  # (x forward, y left, z up; right leg mirrored). Checked against the model by
  # tests/test_workspace_terms.py
  hip: [0.039, 0.135, 0.128]
  # leg_workspace's lateral angle, atan(s r_y / d): reachable -14.1..+20.2 deg at the foot below
  # the hip (the joint's -15..+22.5 deg, less the leg's own offsets), narrowest over depths
  # 0.55-1.1 m and fore-aft angles +-15 deg: -13.6..+19.1 deg. Bounds 12 / 18 deg keep >= 1.1 deg
  # margin.
  outward_deg: 18.0        # lateral lean away from the midline (hip roll +22.5 deg)
  inward_deg: 12.0         # toward the midline (hip roll -15 deg)
  # forward reach of a crouched leg (hip pitch / knee at their limits), largest r_x at depth d:
  # 0.45 m: 0.025, 0.50: 0.053, 0.55: 0.091, 0.60: 0.141, 0.65: 0.214, 0.70: 0.35 (narrowest of
  # lateral angles -12/0/+18 deg). The line 0.9 (d - 0.47) stays below every one of them.
  # Deeper than ~0.75 m the leg's length (leg_length.max) is what bounds the forward reach.
  # 2000 random offsets admitted by leg_workspace, leg_length (0.45..0.98 m) and leg_cone:
  # 1998 reachable to 1 mm with the pelvis upright (the two misses, 0.98 m long and 0.45 m
  # ahead of the hip, by 3.3 mm: inside the verdict's 5 mm). With the pelvis rolled 10/20 deg
  # 1954 / 1405 of them: the retargeting's soft level-sole task pulls the feet off their targets
  # when the hip roll cannot level the sole (with foot_orientation_cost=0 the set is the same
  # at every roll). The paper's turns stay inside (largest residual: turn_then_turn 2.4 mm).
  forward_slope: 0.9       # m ahead per m of depth beyond forward_depth
  forward_depth: 0.47      # m: a foot less deep than this below the hip cannot be ahead of it
  # hip_roll_torque: gear 25 x ctrlrange 4.5 = 112.5 N m (cassie.xml, the verdict's limit), times
  # 0.836 (94 N m; 0.95x until issue 26). The term's hip is fixed relative to the CoM, but the
  # whole-body CoM moves in the pelvis frame with the legs: on the libraries' stance knots the
  # exact moment about the retargeted joint exceeds the term's by up to 2.9 % of the limit in the
  # spin jumps and 12.4 % in the fast turns (feet far apart: turn_speeds 3.5 m/s measured 0.997x
  # with 0.95). 0.836 keeps every entry of run_speeds, turn_speeds and spin_heights <= 0.95x
  # (docs/torque_aware_to.md). The verdict stays the judge.
  hip_roll_max_nm: 94.0
  # motor_torque: the knee only. Over every entry of run_speeds, turn_speeds and spin_heights the
  # other motors stay <= 0.69x (hip pitch), 0.45x (hip yaw) and 0.37x (foot), except hip roll,
  # which has its own exact term (hip_roll_torque). Each bounded motor adds ~10-25 % to a solve
  # (srbm.bench.constraint_cost), so only the one that binds is on.
  torque_motors: [left-knee]
  # The fit itself is within 2.6 % of the knee's limit at a 1 kN foot force on unseen poses inside
  # the TO's stance region (4.9 % over the whole sampled region: the fit file's `accuracy`). The
  # larger error is the term's hip, fixed relative to the CoM, while the real whole-body CoM moves
  # with both legs: on the libraries' stance knots the exact knee torque exceeds the term's by up
  # to 0.4 % of the limit in running, 2 % in spin jumps and 10 % in the turns (wide, crossing
  # feet). 0.86 keeps every library entry's verdict <= 0.95 (0.85: spin_jump height=1.0 yaw=180
  # lands in a crouch so deep that the retargeting misses the CoM by 5.5 mm).
  torque_max_ratio: 0.86
  # stance_yaw (the spin jump's): hip yaw range +-22.5 deg (cassie.xml). 18 deg keeps the
  # take-off's hip yaws within 13.9 deg; 15 deg lands spin_jump height=1.2 at the edge of the
  # leg's reach (CoM 3.5 mm off at touch-down, 1.0 mm at 18 deg). conf/constraints/stance_yaw.yaml
  # and docs/torque_aware_to.md have the measurements
  stance_yaw_deg: 18.0
  # the turn's CoM band, m: the paper asks only p_z(F,N) = p_z(1,1), and the integral of |F|^2
  # rewards short legs, so the turn crouched at its ends (CoM 0.33 m at 0.1-2.0 m/s, legs on
  # L_min) where a turn entered from running should be near running height (run_speeds:
  # 0.88-0.995 m). min 0.72: with 0.68-0.70 the 3.5 m/s turn needs 1.03-1.05x the knee's torque,
  # with 0.75-0.85 1.2-1.6x (measured), so the ends sit below running height. max 0.92: a CoM at
  # 0.97 m, legs vertical at L_max at lift-off, is beyond Cassie's reach (CoM missed by 6-14 mm at
  # the step changes of slow turns)
  turn_min_height: 0.72
  turn_max_height: 0.92
  # the leg-torque fit's sampling (conf/robot/leg_torque/cassie.yaml): CoM-to-foot 0.45..0.98 m,
  # i.e. hip-to-foot ~0.55..1.1; leg_cone 40 deg; leg_workspace's -12..+18 deg sideways, with a
  # margin; the other leg extended 0.85 m below its hip; each pose from its neighbour
  torque_fit: {length: [0.50, 1.12], pitch: [-50.0, 55.0], roll: [-15.0, 21.0], grid: [24, 22, 9],
               other_foot: [depth=0.85], chain: true}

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
  init_noise_joints: [left-hip-roll, left-hip-yaw, left-hip-pitch,           # start states' joint noise (env.init.joint_noise):
                      right-hip-roll, right-hip-yaw, right-hip-pitch]        # the joints outside the closed loops
  pd:                                 # the joint PD loop the actions drive, per leg (hip roll, hip yaw, hip pitch, knee, foot), mirrored
    kp: [100.0, 100.0, 88.0, 96.0, 50.0]      # N m / rad (the OSU Cassie PD gains)
    kd: [10.0, 10.0, 8.0, 9.6, 5.0]           # N m s / rad
    action_scale: [0.4, 0.4, 1.0, 1.0, 1.0]   # rad of set-point offset per unit action
  # the simulator's standing configuration (osudrl/cassie-mujoco-sim qpos_init) for the 35-qpos
  # model: pelvis slide x/y/z + ball quaternion, then 14 joints per leg
  standing_qpos: [0, 0, 1.01, 1, 0, 0, 0,
                  0.0045, 0, 0.4973, 0.9785, -0.0164, 0.01787, -0.2049, -1.1997, 0, 1.4267, 0, -1.5244, 1.5244, -1.5968,
                  -0.0045, 0, 0.4973, 0.9786, 0.00386, -0.01524, -0.2051, -1.1997, 0, 1.4267, 0, -1.5244, 1.5244, -1.5968]
