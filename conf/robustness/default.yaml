# @package robustness
# task=robustness (srbm/rl/robustness.py): each scenario x each speed, `episodes` randomized
# episodes from the training start states, the policy's deterministic actions (speeds, episodes
# and steps: the schema srbm/rl/schema.py, RobustnessConfig). A scenario's `terms` are event
# terms (srbm/env/randomization.py) added to the `randomization` group's (a term of the same name
# replaces that one); `grid` crosses values of their params ({term: {param: [values]}}), one
# variant per combination. Drop one with ~robustness.scenarios.<name>.
defaults:
  - /schema/robustness/robustness@_here_
  - _self_

scenarios:
  plain: {}                   # the training randomization only
  push:                       # a 0.1 s push on the pelvis 2 s into the episode
    terms:
      push: {func: push, mode: interval, params: {force: 200, direction_deg: 0, duration: 0.1, time: 2.0}}
    grid:
      push: {force: [100, 200, 300], direction_deg: [0, 90, 180, 270]}   # 0: from behind, 90: from the right
  friction:                   # one floor friction for every episode (training draws 0.35-1.1)
    terms:
      ground_friction: {func: ground_friction, params: {range: [0.25, 0.25]}}
    grid:
      ground_friction: {range: [[0.15, 0.15], [0.25, 0.25], [0.35, 0.35]]}
