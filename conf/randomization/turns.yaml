# @package randomization
# The paper's randomization (table II) plus issue 24's command mix for the turn fine-tune
# (srbm/env/turns.py, command_mix): per episode, with probability 0.5 one or two turns of +-90°
# at times uniform in 0.5-4.0 s (a second one asked for during the first waits for its end), else
# with probability 0.25 (a quarter of all episodes) one speed step at 1.0-4.0 s to a speed uniform
# in the commanded range, else plain running at a random speed. Turns need the joined-turn
# libraries (env.turns.libraries) and a speed in their range, 0.5-3.0 m/s: a turn asked for
# outside it is refused and the episode runs straight.
defaults:
  - paper
  - _self_

name: turns
terms:
  commands: {func: command_mix, mode: interval,
             params: {turn_fraction: 0.5, step_fraction: 0.25, count: [1, 2], window: [0.5, 4.0],
                      angles: [90, -90], step_window: [1.0, 4.0]}}
