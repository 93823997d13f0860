# @package constraints
defaults:
  - /schema/constraints/mode_duration@mode_duration
  - _self_

mode_duration:
  scale: 1.0    # multiplies the maneuver's duration bounds outward (1 = as declared)
