# @package env.command
# A new goal speed is followed by a ramp of the commanded speed at `rate`, the reference switching
# between steady running references at the rounded speed (srbm/env/commands.py). The schema's
# defaults (srbm/env/schema.py, CommandConfig); env/command=speed_changes splices in the TO's
# speed changes instead.
