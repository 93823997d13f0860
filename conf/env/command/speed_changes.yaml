# @package env.command
# A new goal speed is followed by the TO's joined speed change into the one of these end speeds
# nearest it on the way to it (when more than `transition_min` m/s away), spliced in at the lead
# foot's next touch-down (srbm/env/speed_changes.py); what is left to the goal is ramped. The libraries:
#   python -m srbm -m library=speed_changes end_speed=0.5,1.0,1.5,2.0,2.5,3.0
transitions:
  - outputs/libraries/speed_change_to_0.5
  - outputs/libraries/speed_change_to_1.0
  - outputs/libraries/speed_change_to_1.5
  - outputs/libraries/speed_change_to_2.0
  - outputs/libraries/speed_change_to_2.5
  - outputs/libraries/speed_change_to_3.0
