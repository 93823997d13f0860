# @package reward
# Reference-free baseline (periodic reward composition, Siekmann et al. 2021): clock-phased
# foot force (penalised in swing) and foot speed (penalised in stance) plus velocity tracking,
# on the same clock (phase of the commanded speed's reference period) the policy observes.
# Left stance on phase [0, 0.5), right on [0.5, 1): a grounded run. Weights are ours.
defaults:
  - /schema/reward/reward@_here_
  - _self_

name: reference_free
terms:
  foot_force: {func: periodic_foot_force, weight: 0.3,
               params: {offsets: [0.0, 0.5], stance_fraction: 0.5, sigma: 0.02, force_scale: 0.01}}
  foot_speed: {func: periodic_foot_speed, weight: 0.3,
               params: {offsets: [0.0, 0.5], stance_fraction: 0.5, sigma: 0.02, speed_scale: 1.0}}
  velocity_x: {func: velocity_command, weight: 0.35, params: {axis: x, scale: 1.0}}
  velocity_y: {func: velocity_command, weight: 0.1, params: {axis: y, scale: 1.0}}
  upright: {func: upright, weight: 0.1, params: {scale: 1.0}}
  hip_roll: {func: joint_velocity, weight: 0.1, params: {joints: robot.joint_groups.hip_roll, scale: 1.0}}
  hip_yaw: {func: joint_velocity, weight: 0.1, params: {joints: robot.joint_groups.hip_yaw, scale: 1.0}}
  action_rate: {func: action_rate, weight: 0.05, params: {scale: 1.0}}
