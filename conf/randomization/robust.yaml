# @package randomization
# The paper's randomization (table II) plus the disturbances of the robustness table (issue 23),
# for training a policy that copes with them (docs/robustness.md): random pushes on the pelvis,
# changes of the commanded speed, lower ground friction, bumpy ground (needs env.terrain.enabled=true). What each term
# does: srbm/env/randomization.py, srbm/env/commands.py, srbm/env/terrain.py.
defaults:
  - paper
  - _self_

name: robust
terms:
  # wider than the paper's [0.35, 1.1], so that the robustness table's 0.25 is inside training
  ground_friction: {params: {range: [0.2, 1.1]}}
  pushes: {func: random_pushes, mode: interval,
           params: {force: [50, 250], duration: [0.05, 0.2], mean_interval: 3.0, after: 1.0}}
  speed_changes: {func: speed_changes, mode: interval, params: {mean_interval: 3.0, after: 1.0}}
  terrain: {func: terrain, params: {amplitude: 0.03, bump_size: 0.3, flat: 0.5}}
