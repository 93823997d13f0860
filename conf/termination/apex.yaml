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
      bodies: '${oc.select:robot.model.fall_bodies,${default_robot:fall_bodies}}'   # the robot's (conf/robot/<name>.yaml)
  pelvis_low: {func: pelvis_height, params: {min_height: 0.4}}   # apex: height < 0.4 m
  tilted: {func: tilt, params: {max_angle: 0.8}}
  low_reward: {func: reward_below, params: {threshold: 0.3, grace_steps: 0}}   # apex: reward < 0.3
