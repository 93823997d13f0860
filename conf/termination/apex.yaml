# @package termination
# Terminations of osudrl/apex (cassie/cassie_traj.py): pelvis below 0.4 m or step reward below
# 0.3; diverged, fall contacts and tilt as in roadrunner.yaml (ours).
defaults:
  - /schema/termination/termination@_here_
  - _self_

name: apex
terms:
  diverged: {func: diverged}
  fallen:
    func: fall_contact
    params:
      bodies: robot.fall_bodies   # the env's robot's (conf/robot/<name>.yaml model.fall_bodies; srbm/env/manager.py)
  pelvis_low: {func: pelvis_height, params: {min_height: 0.4}}   # apex: height < 0.4 m
  tilted: {func: tilt, params: {max_angle: 0.8}}
  low_reward: {func: reward_below, params: {threshold: 0.3, grace_steps: 0}}   # apex: reward < 0.3
