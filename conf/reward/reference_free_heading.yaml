# @package reward
# Issue 24's ablation of the turn reference: the reference-free reward (reference_free.yaml) and a
# commanded-heading term, for the turns without a turn reference (env.turns.reference=heading:
# the heading frame, which velocity_x/velocity_y/upright are taken in, turns by the angle at once).
# The heading term's weight is ours.
defaults:
  - reference_free
  - _self_

name: reference_free_heading
terms:
  heading: {func: commanded_heading, weight: 0.1, params: {scale: 1.0}}
