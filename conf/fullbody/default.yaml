# Full-body retargeting of every SRBM trajectory onto the composed robot (srbm.fullbody): mink IK and the kinematics verdict.
# Every setting and its reason lives once, in the schema srbm/fullbody/config.py
# (RetargetConfig: swing apex 0.10 m, IK tolerances 0.1 mm, task costs; FeasibilityTolerances:
# CoM and stance feet within 5 mm, closed chains within 1 mm, joints in range, motor torque at
# most gear x ctrlrange). Override any of them here or on the command line, e.g.
#   python -m srbm fullbody.tolerances.torque_ratio=0.8 fullbody.retarget.swing_apex_m=0.15
# fullbody.enabled=false: no retargeting, no verdict (the SRBM alone, as in the paper).
defaults:
  - /schema/fullbody@_here_
  - _self_
