# @package termination
# Episode terminations as declared terms {func, params} (srbm/env/terminations.py); the first
# term that fires names the episode's end ("termination_reason", metrics.csv terminated_<name>).
# Defaults from osudrl/roadrunner (env/): the episode ends when the base height drops below 0.6 m
# or the step reward below 0.4; the rest are ours.
defaults:
  - /schema/termination/termination@_here_
  - _self_

name: roadrunner
terms:
  diverged: {func: diverged}                            # ours: the simulation blew up (required)
  fallen:                                               # ours: a non-foot body touches the floor
    func: fall_contact
    params:
      bodies: robot.fall_bodies   # the env's robot's (conf/robot/<name>.yaml model.fall_bodies; srbm/env/manager.py)
  pelvis_low: {func: pelvis_height, params: {min_height: 0.6}}   # roadrunner: base height < 0.6 m
  tilted: {func: tilt, params: {max_angle: 0.8}}        # ours: pelvis z axis > 0.8 rad from vertical
  low_reward: {func: reward_below, params: {threshold: 0.4, grace_steps: 0}}   # roadrunner: reward < 0.4
