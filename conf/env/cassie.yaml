# @package env
# Cassie running environment (paper §V): 40 Hz policy over MuJoCo, 250-step episodes.
# Every setting and its default lives once, in the schema srbm/env/schema.py (EnvConfig); this
# file states only what differs from it. Layout of the observation and the initial-state
# distribution: srbm/env/locomotion_env.py (module docstring). Terminations: the `termination` group
# (conf/termination/). MuJoCo's solver and timestep: env/sim=fast (default, measured in
# docs/benchmarks.md) | paper (2 kHz PGS, the model's own), or any key, e.g. env.sim.timestep=0.0005.
defaults:
  - /schema/env/locomotion@_here_
  - sim: fast
  - observation: paper          # the observation's terms (conf/env/observation/)
  - _self_

name: cassie
robot: ${oc.select:robot.model,null}   # the composed robot's description (conf/robot/<name>.yaml: model); null: the default robot's
pd:                       # the robot's PD loop (conf/robot/cassie.yaml model.pd); null: the env's robot's; env.pd.kp=[...] overrides it
  kp: ${oc.select:robot.model.pd.kp,null}
  kd: ${oc.select:robot.model.pd.kd,null}
  action_scale: ${oc.select:robot.model.pd.action_scale,null}
init:
  # init.joint_noise (rad) on the joints outside Cassie's closed loops
  noisy_joints: [left-hip-roll, left-hip-yaw, left-hip-pitch, right-hip-roll, right-hip-yaw, right-hip-pitch]
