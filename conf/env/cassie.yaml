# @package env
# Cassie running environment (paper §V): 40 Hz policy over 2 kHz MuJoCo, 250-step episodes.
# Layout of the observation, the initial-state distribution and the terminations:
# srbm/env/cassie_env.py (module docstring).
defaults:
  - /schema/env/cassie@_here_
  - _self_

name: cassie
backend: mujoco
rates:
  sim_hz: 2000.0          # the model's 0.5 ms timestep
  policy_hz: 40.0         # 50 substeps per policy step
pd:                       # joint-space gains per leg (hip roll, hip yaw, hip pitch, knee, foot), mirrored
  kp: [100.0, 100.0, 88.0, 96.0, 50.0]   # N m / rad (the OSU Cassie PD gains)
  kd: [10.0, 10.0, 8.0, 9.6, 5.0]        # N m s / rad
  action_scale: [0.4, 0.4, 1.0, 1.0, 1.0]  # rad of set-point offset per unit action
episode_steps: 250        # 6.25 s at 40 Hz
clock_smoothing: 0.05     # s: ramp width of the piecewise-linear reference clock
termination:
  min_pelvis_height: 0.4  # m
  max_tilt: 0.8           # rad from vertical
  fall_contact_bodies: [cassie-pelvis, left-hip-roll, left-hip-yaw, left-hip-pitch, left-knee,
                        left-shin, right-hip-roll, right-hip-yaw, right-hip-pitch, right-knee, right-shin]
  max_joint_velocity: 1000.0   # |qvel| above this counts as a diverged simulation
init:
  random_phase: true
  velocity_fraction: 1.0
  velocity_noise: 0.1     # m/s
  angular_velocity_noise: 0.1   # rad/s
  tilt_noise: 0.05        # rad
  yaw_noise: 0.05         # rad
  joint_noise: 0.05       # rad, on the joints outside Cassie's closed loops
  noisy_joints: [left-hip-roll, left-hip-yaw, left-hip-pitch, right-hip-roll, right-hip-yaw, right-hip-pitch]
  ground_clearance: 0.0
observation:
  foot_point: [0.01965, 0.05375, 0.0]   # in the foot frame (the simulator's left-foot-pt site)
command:
  speed: null             # fixed commanded speed, m/s; null -> uniform in speed_range
  speed_range: null       # [lo, hi]; null -> the reference provider's range (the library's)
