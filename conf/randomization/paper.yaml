# @package randomization
# Dynamics randomization of the paper (table II), drawn at every episode start from the
# robot's seeded generator (every term's mode is the schema's default, reset: srbm/env/schema.py,
# EventTermConfig). What each term changes: srbm/env/randomization.py.
defaults:
  - /schema/randomization/randomization@_here_
  - _self_

name: paper
terms:
  policy_rate: {func: policy_rate, params: {range: [0.95, 1.05]}}
  joint_damping: {func: joint_damping, params: {range: [0.5, 3.5], joints: null, per_element: true}}
  joint_mass: {func: body_mass,
               params: {range: [0.5, 1.5], bodies: null, per_element: true, scale_inertia: true}}
  ground_friction: {func: ground_friction, params: {range: [0.35, 1.1]}}
