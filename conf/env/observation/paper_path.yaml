# The paper's observation (conf/env/observation/paper.yaml, in its order) and, after it, the
# robot's place relative to its reference path (srbm/env/path.py: the running reference's
# straight line at the commanded heading, fixed at the episode's start): 44 + 1 + 2 = 47 numbers
# for Cassie. Without them a policy cannot see the sideways drift of a long episode (issue 23).
# `train.init_from=policies/run_reference.pt env/observation=paper_path` widens a policy of the
# paper's layout onto it (srbm/rl/widen.py: the new inputs' weights start at zero).
defaults:
  - paper               # conf/env/observation/paper.yaml; what follows is what it adds
  - _self_

terms:
  path_lateral_offset: {func: path_lateral_offset}   # CoM across the path's heading, left positive, m
  path_heading_error: {func: path_heading_error}     # sin, cos of pelvis heading - path heading
