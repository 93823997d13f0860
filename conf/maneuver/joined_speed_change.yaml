# A change of running speed that joins running at both ends (ours, issues 23 and 24): it starts
# in the running cycle's state at a touch-down of the `lead` foot (left: phase 0) at `speed` and
# ends in the state at the same touch-down at `end_speed`, over `steps` single stances
# (srbm/to/maneuvers/joined_speed_change.py; the state and its units: srbm/gait_join.py). Both
# states come from the running reference the environment serves (reference.library, default
# run_speeds, built on first use). `python -m srbm maneuver=joined_speed_change speed=3.0 end_speed=0.5`.
# This file states only what differs from the schema, JoinedSpeedChange.Settings.
defaults:
  - /schema/maneuver/joined_speed_change@_here_
  - _self_

name: joined_speed_change
speed: ${param:speed}     # the running speed it starts in, m/s; top-level alias speed=
end_speed: ${param:end_speed}   # the running speed it ends in, m/s; alias end_speed=
steps: ${param:steps}     # single stances, even (4: JoinedSpeedChange.Settings says why)
min_height: ${oc.select:robot.limits.turn_min_height,null}   # m; a robot without `limits:`: off
