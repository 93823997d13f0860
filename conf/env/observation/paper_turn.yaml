# paper_path (conf/env/observation/paper_path.yaml, in its order) and, after it, the turn command
# (srbm/env/turns.py): the commanded heading relative to the pelvis and the turn's own clock.
# 47 + 2 + 1 = 50 numbers for Cassie. Every block is in the heading frame, so one policy serves
# every heading: the pelvis orientation is taken relative to the reference's heading (the world
# frame until the first turn: base_orientation, frame heading), the path terms relative to the
# path, which turns with the reference; the others are pelvis-frame or joint quantities.
# `train.init_from=policies/run_reference.pt env/observation=paper_turn` widens a policy of the
# paper's (or paper_path's) layout onto it (srbm/rl/widen.py: the new inputs' weights start at zero).
defaults:
  - paper_path          # conf/env/observation/paper_path.yaml; what follows is what it adds
  - _self_

terms:
  heading_command: {func: heading_command}   # sin, cos of commanded heading - pelvis heading
  turn_progress: {func: turn_progress}       # 0 -> 1 over a turn, 0 outside turns
