# @package reward
# The paper's reference reward (reference.yaml) and a term for a stance that asks the floor for
# little friction (issue 23: at friction 0.25 and 3 m/s the robot's stance asks for a p95 of 0.34,
# the reference for 0.20; docs/robustness.md, "What the robot asks of the floor"). The term and
# its weight are ours: exp(-10 sum_feet max(0, |F_xy| / F_z - 0.2)) over the loaded feet.
defaults:
  - reference
  - _self_

name: reference_low_slip
terms:
  friction_ratio: {func: friction_ratio, weight: 0.15, params: {limit: 0.2, min_force: 50.0, scale: 10.0}}
