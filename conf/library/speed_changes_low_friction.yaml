# @package _global_
# The joined speed changes of speed_changes.yaml (its comments say what they are) within a
# friction cone of mu = 0.3, below the paper randomization's lowest floor (0.35; table II):
#   python -m srbm -m library=speed_changes_low_friction end_speed=0.5,1.0,1.5,2.0,2.5,3.0
# Solved within mu = 0.6 the fast changes use all of it (largest |F_xy|/F_z 0.60 for 3.0 -> 0.5
# and 0.5 -> 3.0 m/s), more than a third of the paper's floors and 44 % of the robust
# randomization's (0.2-1.1) give. Within 0.3 they keep 4 stances and their time (3.0 -> 0.5 m/s:
# 1.28 s against 1.27 s, 89 % of the motor torque against 85 %); within 0.2 IPOPT finds no
# solution in 4 stances (measured, 3.0 <-> 0.5 m/s). env/command=speed_changes_low_friction reads them.
defaults:
  - speed_changes
  - _self_

constraints:
  friction_cone:
    mu: 0.3
library:
  name: speed_change_low_friction_to_${end_speed}
