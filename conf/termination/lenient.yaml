# @package termination
# The terminations before issue 9 (ours): pelvis below 0.4 m, tilt, fall contacts, diverged;
# no reward threshold. 87-90 % of the 2026-12-12 experiment's episodes ended "pelvis_low".
defaults:
  - /schema/termination/termination@_here_
  - _self_

name: lenient
terms:
  diverged: {func: diverged}
  fallen:
    func: fall_contact
    params:
      bodies: robot.fall_bodies   # the env's robot's (conf/robot/<name>.yaml model.fall_bodies; srbm/env/manager.py)
  pelvis_low: {func: pelvis_height, params: {min_height: 0.4}}
  tilted: {func: tilt, params: {max_angle: 0.8}}
