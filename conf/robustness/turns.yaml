# @package robustness
# Turns on command (issue 24, srbm/env/turns.py): `python -m srbm task=robustness robustness=turns
# checkpoint=... env/sim=paper`. One turn asked for 1 s into a 10 s episode (400 steps: the
# turn starts at the lead foot's next touch-down and lasts 3 running periods, up to 2.6 s at
# 0.5 m/s, and is judged 2 s after its end), left and right, at each speed. The table adds the
# turn success of srbm/rl/eval_episodes.py (no fall; 2 s after the turn heading within 10° of
# the target, speed within 0.25 m/s) and the path's largest deviation from the reference path.
# Speeds must lie in the turn libraries' range, 0.5-3.0 m/s. The speed steps 3.0 -> 0.5 and
# 0.5 -> 3.0 m/s 2 s in give the survival and the time to settle within 0.2 m/s.
defaults:
  - /schema/robustness/robustness@_here_
  - _self_

speeds: [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]   # 10 episodes each (the schema's)
steps: 400
scenarios:
  turn:
    env: {episode_steps: 400}
    terms:
      turn: {func: turn, mode: interval, params: {time: 1.0, angle: 90}}
    grid:
      turn: {angle: [90, -90]}
  step_down:
    env: {episode_steps: 400}
    speeds: [3.0]
    terms:
      speed_step: {func: speed_step, mode: interval, params: {time: 2.0, to: 0.5}}
  step_up:
    env: {episode_steps: 400}
    speeds: [0.5]
    terms:
      speed_step: {func: speed_step, mode: interval, params: {time: 2.0, to: 3.0}}
