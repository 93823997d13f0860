# @package robustness
# task=robustness (srbm/rl/robustness.py): each scenario x each speed, `episodes` randomized
# episodes from the training start states, the policy's deterministic actions (speeds, episodes
# and steps: the schema srbm/rl/schema.py, RobustnessConfig). A scenario's `terms` are event
# terms (srbm/env/randomization.py) added to the `randomization` group's (a term of the same name
# replaces that one); `grid` crosses values of their params ({term: {param: [values]}}), one
# variant per combination. Drop one with ~robustness.scenarios.<name>.
defaults:
  - /schema/robustness/robustness@_here_
  - _self_

scenarios:
  plain: {}                   # the training randomization only
  push:                       # a 0.1 s push on the pelvis 2 s into the episode
    terms:
      push: {func: push, mode: interval, params: {force: 200, direction_deg: 0, duration: 0.1, time: 2.0}}
    grid:
      push: {force: [100, 200, 300], direction_deg: [0, 90, 180, 270]}   # 0: from behind, 90: from the right
  friction:                   # one floor friction for every episode (training draws 0.35-1.1)
    terms:
      ground_friction: {func: ground_friction, params: {range: [0.25, 0.25]}}
    grid:
      ground_friction: {range: [[0.15, 0.15], [0.25, 0.25], [0.35, 0.35]]}
  speed_step:                 # the goal steps 2 s into the episode, from the cell's speed (srbm/env/commands.py)
    terms:
      speed_step: {func: speed_step, mode: interval, params: {time: 2.0, to: 0.5}}
    grid:
      speed_step: {to: [0.5, 3.0]}
  mass:                       # every body's mass (and inertia) scaled by one factor (training draws 0.5-1.5 per body)
    terms:
      joint_mass: {func: body_mass, params: {range: [1.2, 1.2], bodies: null, per_element: false, scale_inertia: true}}
    grid:
      joint_mass: {range: [[0.8, 0.8], [1.2, 1.2], [1.4, 1.4]]}
  long:                       # 1000-step episodes (25 s): the drift from the reference path
    env: {episode_steps: 1000}
    steps: 1000
  sensor_noise:               # Gaussian noise on the gyro and the joint encoders' velocities (std)
    env: {observation: {noise: {pelvis_angular_velocity: 0.1, motor_velocity: 0.5}}}
    grid:
      env: {observation.noise.pelvis_angular_velocity: [0.1, 0.3], observation.noise.motor_velocity: [0.5, 1.5]}
  latency:                    # the set-points take effect this long into each 25 ms step
    grid:
      env: {action_latency: [0.005, 0.01, 0.02]}
  bumps:                      # random bumps of +-amplitude on a 0.3 m grid (a height-field floor)
    env: {terrain: {enabled: true}}
    terms:
      terrain: {func: terrain, params: {amplitude: 0.03, bump_size: 0.3}}
    grid:
      terrain: {amplitude: [0.02, 0.03, 0.05]}
  step:                       # a step up (+) or down (-) 2 m ahead of the start
    env: {terrain: {enabled: true}}
    terms:
      terrain: {func: terrain, params: {amplitude: 0.0, step_height: 0.05, step_at: 2.0}}
    grid:
      terrain: {step_height: [-0.1, -0.05, 0.05, 0.1]}
