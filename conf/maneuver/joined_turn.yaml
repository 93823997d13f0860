# A turn that joins the running gait (ours, issue 24): both ends in the running cycle's state at
# a touch-down of the `lead` foot (left: phase 0) at the same speed, the end turned by `angle`
# (srbm/to/maneuvers/joined_turn.py; the state and its units: srbm/gait_join.py). The state
# comes from the running reference the environment serves (reference.library, default
# run_speeds, built on first use), so the turn and the running it is spliced into come from one
# library.
# This file states only what differs from the schema, JoinedTurn.Settings. Of the turn's CoM band
# (conf/robot/<name>.yaml `limits:`) only the lower side: Cassie's upper side, 0.92 m, is below
# running height at 0.1-2.0 m/s (run_speeds 0.93-0.995 m), and the ends are running's anyway.
defaults:
  - /schema/maneuver/joined_turn@_here_
  - _self_

name: joined_turn
speed: ${param:speed}   # the running speed it joins, m/s; top-level alias speed=
angle: ${param:angle}   # total heading change, deg (+ = left)
steps: ${param:steps}   # single stances, even (6: JoinedTurn.Settings says why)
min_height: ${oc.select:robot.limits.turn_min_height,null}   # m; a robot without `limits:`: off
