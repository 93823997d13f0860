# @package _global_
# +90° turns that joined_turn_speeds' floor friction would not carry, solved within a friction
# cone of mu = 0.3, below the paper randomization's lowest floor (0.35; table II). Measured
# (2026-12-25, stage 3 of the turn fine-tune, +90° at 3 m/s, 10 episodes per floor): with
# joined_turn_speeds, whose fast entries ride its mu = 0.6 cone (largest |F_xy|/F_z 0.60 at
# 2-3 m/s), 10 of 10 turns succeed on floors of 0.6 and 1.0, 5 at 0.5, 3 at 0.45 and none at
# 0.35. Within mu = 0.3 a 6-step turn has no full-body-feasible solution at 1.5-2 m/s (the
# retargeted CoM 6.6-7 mm off) and at 3 m/s asks 1.36x the hip-pitch torque; 10 steps are
# feasible at every speed (86 % of the motor torque at 3 m/s), with the middle stances kept to
# 0.97 m of leg (inner_leg_length_max; at 0.5 m/s full reach puts the CoM 5.6 mm off).
# -90°: joined_turn_low_friction_right_speeds. The environment reads them with
# env.turns.libraries.left=outputs/libraries/joined_turn_low_friction_speeds (and .right=).
defaults:
  - joined_turn_speeds
  - _self_

constraints:
  friction_cone:
    mu: 0.3
maneuver:
  steps: 10
  inner_leg_length_max: 0.97   # m
library:
  name: joined_turn_low_friction_speeds
