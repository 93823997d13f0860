# @package constraints
defaults:
  - /schema/constraints/max_yank@max_yank
  - _self_

max_yank:
  max: ${robot.yank_max}            # |ΔF_z| ≤ Ḟ_max h between knots
  ramp_at_contact_changes: true     # also from/to zero force at touchdown/liftoff (ours)
