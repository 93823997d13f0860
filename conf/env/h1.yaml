# @package env
# The H1 running environment: conf/env/cassie.yaml's setting (40 Hz policy, 250-step episodes,
# the paper's observation terms) on the H1: its PD loop (conf/robot/h1.yaml model.pd), its noisy
# joints and foot point. Selected by robot=h1 (conf/robot/h1.yaml).
defaults:
  - /schema/env/locomotion@_here_
  - sim: fast
  - observation: paper          # no passive joints: 36 numbers for the H1's 10 leg motors
  - _self_

name: h1
robot: ${oc.select:robot.model,null}
pd:                       # the robot's PD loop (conf/robot/h1.yaml model.pd); null: the env's robot's; env.pd.kp=[...] overrides it
  kp: ${oc.select:robot.model.pd.kp,null}
  kd: ${oc.select:robot.model.pd.kd,null}
  action_scale: ${oc.select:robot.model.pd.action_scale,null}
init:
  noisy_joints: [left_hip_yaw_joint, left_hip_roll_joint, left_hip_pitch_joint,
                 right_hip_yaw_joint, right_hip_roll_joint, right_hip_pitch_joint]
observation:
  foot_point: [0.0, 0.0, -0.070]   # the foot sites of conf/robot/h1.yaml, ankle frame
