# @package env
# The H1 running environment: conf/env/cassie.yaml's setting (40 Hz policy, 250-step episodes,
# the paper's observation terms) with the H1's PD loop. Selected by robot=h1 (conf/robot/h1.yaml).
defaults:
  - /schema/env/locomotion@_here_
  - sim: fast
  - observation: paper          # no passive joints: 36 numbers for the H1's 10 leg motors
  - _self_

name: h1
robot: ${oc.select:robot.model,null}
pd:                       # per leg (hip yaw, hip roll, hip pitch, knee, ankle), mirrored
  kp: [200.0, 200.0, 200.0, 300.0, 40.0]   # N m / rad (Unitree's H1 gains, unitree_rl_gym)
  kd: [5.0, 5.0, 5.0, 6.0, 2.0]            # N m s / rad
  action_scale: [0.4, 0.4, 1.0, 1.0, 0.5]  # rad of set-point offset per unit action
init:
  noisy_joints: [left_hip_yaw_joint, left_hip_roll_joint, left_hip_pitch_joint,
                 right_hip_yaw_joint, right_hip_roll_joint, right_hip_pitch_joint]
observation:
  foot_point: [0.0, 0.0, -0.070]   # the foot sites of conf/robot/h1.yaml, ankle frame
