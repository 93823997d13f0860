# @package randomization
# robust.yaml plus side pushes aimed at the late swing (issue 23: at 0.5 m/s a side push with the
# swing foot on its side and that foot's touch-down < 0.2 s away fells run_robust.pt 23 times in
# 32; docs/robustness.md, "When a side push fells it"). About one such push per 6 s besides the
# random ones; the term: srbm/env/randomization.py, swing_pushes.
defaults:
  - robust
  - _self_

name: robust_swing
terms:
  swing_pushes: {func: swing_pushes, mode: interval,
                 params: {force: [150, 250], duration: [0.05, 0.15], mean_interval: 6.0, after: 1.0,
                          swing_progress: [0.5, 1.0], spread_deg: 30.0}}
