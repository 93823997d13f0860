# @package reward
# Reference-based reward of the paper (§V, eqs. r_q ... r_hip yaw): each term is
# weight * exp(-...) with the paper's coefficient as its weight; the total is divided by the sum
# of the weights (2.45; normalize, the schema's default, srbm/env/schema.py RewardConfig).
# Term functions: srbm/env/rewards.py.
defaults:
  - /schema/reward/reward@_here_
  - _self_

name: reference
terms:
  # r_q = 0.05 exp(-d(q, q_ref))                       pelvis vs SRBM orientation
  orientation: {func: orientation, weight: 0.05, params: {scale: 1.0}}
  # r_v = 0.35 exp(-|v_x - v_x^ref|) + 0.1 exp(-|v_y - v_y^ref|) + 0.1 exp(-|v_z - v_z^ref|)
  velocity_x: {func: com_velocity, weight: 0.35, params: {axis: x, scale: 1.0}}
  velocity_y: {func: com_velocity, weight: 0.1, params: {axis: y, scale: 1.0}}
  velocity_z: {func: com_velocity, weight: 0.1, params: {axis: z, scale: 1.0}}
  # r_L = 0.15 exp(-||L - L_ref||),  L = J w about the CoM
  angular_momentum: {func: angular_momentum, weight: 0.15, params: {scale: 1.0, frame: body}}
  # r_pf = 0.15 exp(-|20 (p_fx - p_fx^ref)|) + 0.15 exp(-|20 (p_fy - p_fy^ref)|), feet relative to the CoM
  foot_x: {func: foot_position, weight: 0.15, params: {axis: x, scale: 20.0}}
  foot_y: {func: foot_position, weight: 0.15, params: {axis: y, scale: 20.0}}
  # r_clock = 0.3 exp(-|F_clock|): foot force in reference swing, foot speed in reference stance
  clock: {func: clock, weight: 0.3, params: {force_scale: 0.01, speed_scale: 1.0}}
  # r_q_foot = 0.3 exp(-|d(q_foot, q_foot^ref)|): feet level and facing the reference heading
  foot_orientation: {func: foot_orientation, weight: 0.3, params: {scale: 1.0}}
  # r_z_foot = 0.3 exp(-|z_foot - z_foot^des|): swing apex height
  foot_height: {func: foot_height, weight: 0.3, params: {height: 0.15, scale: 1.0}}
  # r_drift = 0.3 if |p_y| < 0.2 else 0.3 exp(-|15 p_y|)
  lateral_drift: {func: lateral_drift, weight: 0.3, params: {deadband: 0.2, scale: 15.0}}
  # r_hip_roll = 0.1 exp(-|w_hip_roll|),  r_hip_yaw = 0.1 exp(-|w_hip_yaw|)
  hip_roll: {func: joint_velocity, weight: 0.1, params: {joints: robot.joint_groups.hip_roll, scale: 1.0}}
  hip_yaw: {func: joint_velocity, weight: 0.1, params: {joints: robot.joint_groups.hip_yaw, scale: 1.0}}
