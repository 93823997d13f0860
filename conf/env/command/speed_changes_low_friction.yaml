# @package env.command
# env/command=speed_changes with the speed changes solved within a friction cone of 0.3
# (conf/library/speed_changes_low_friction.yaml says why). The libraries:
#   python -m srbm -m library=speed_changes_low_friction end_speed=0.5,1.0,1.5,2.0,2.5,3.0
transitions:
  - outputs/libraries/speed_change_low_friction_to_0.5
  - outputs/libraries/speed_change_low_friction_to_1.0
  - outputs/libraries/speed_change_low_friction_to_1.5
  - outputs/libraries/speed_change_low_friction_to_2.0
  - outputs/libraries/speed_change_low_friction_to_2.5
  - outputs/libraries/speed_change_low_friction_to_3.0
