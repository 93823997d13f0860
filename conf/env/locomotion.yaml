# @package env
# The running environment (paper §V) of the composed robot: a 40 Hz policy over MuJoCo,
# 250-step episodes. Everything robot-specific comes from the robot's description
# (conf/robot/<name>.yaml, `model:`): its parts, its PD loop (model.pd), the joints the start
# states perturb (model.init_noise_joints) and its point feet (model.foot_sites).
# Every setting and its default lives once, in the schema srbm/env/schema.py (EnvConfig); this
# file states only what differs from it. Layout of the observation and the initial-state
# distribution: srbm/env/locomotion_env.py (module docstring). Terminations: the `termination` group
# (conf/termination/). MuJoCo's solver and timestep: env/sim=fast (default, measured in
# docs/benchmarks.md) | paper (2 kHz PGS, the model's own), or any key, e.g. env.sim.timestep=0.0005.
defaults:
  - /schema/env/locomotion@_here_
  - sim: fast
  - observation: paper          # the observation's terms (conf/env/observation/)
  - command: ramp               # how a speed step is followed: ramp | speed_changes (conf/env/command/)
  - _self_

name: ${oc.select:robot.model.name,cassie}   # the robot whose env this is (a conf/robot/<name>.yaml)
robot: ${oc.select:robot.model,null}   # the composed robot's description (conf/robot/<name>.yaml: model); null: env.name's
pd:                       # the robot's PD loop (model.pd); null: the env's robot's; env.pd.kp=[...] overrides it
  kp: ${oc.select:robot.model.pd.kp,null}
  kd: ${oc.select:robot.model.pd.kd,null}
  action_scale: ${oc.select:robot.model.pd.action_scale,null}
init:
  noisy_joints: ${oc.select:robot.model.init_noise_joints,null}   # init.joint_noise (rad) on these; null: the env's robot's
