# The paper's observation (§V-A: orientation, angular velocity, estimated foot positions, motor
# and unactuated joint states, the command, the clock), in the order of the published policies:
# 44 numbers for Cassie (4 + 3 + 3 + 3 + 10 + 10 + 4 + 4 + 1 + 2). Each block is a declared term
# {func, params, noise, clip} of srbm/env/observations.py; its width comes from the term (the
# robot's motor and passive-joint counts), so another robot gets its own sizes from the same list.
# tests/test_observations.py pins this order against the published layout.
defaults:
  - /schema/env/observation@_here_
  - _self_

terms:
  pelvis_orientation: {func: base_orientation}           # base quaternion w x y z, world frame
  pelvis_angular_velocity: {func: base_angular_velocity} # base frame, rad/s
  left_foot_position: {func: foot_position, params: {foot: 0}}    # foot point - base origin, base frame, m
  right_foot_position: {func: foot_position, params: {foot: 1}}
  motor_position: {func: motor_position}                 # robot.model.motors order, rad
  motor_velocity: {func: motor_velocity}                 # rad/s
  passive_joint_position: {func: passive_joint_position} # robot.model.passive_joints, rad
  passive_joint_velocity: {func: passive_joint_velocity} # rad/s
  commanded_speed: {func: commanded_speed}               # m/s
  clock: {func: clock}                                   # sin, cos of 2 pi phase of the looped reference
