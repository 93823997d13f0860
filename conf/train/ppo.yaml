# @package train
# PPO with an LSTM policy (paper §V-B, table I). Every setting, its default and its source
# ([table I] / [§V-A] for the paper's values; the rest are ours) lives once, in the schema
# srbm/rl/schema.py (TrainConfig); the loop: srbm/rl/trainer.py. This file states only what
# differs from the schema; override any setting on the command line, e.g. train.sgd.epochs=3.
defaults:
  - /schema/train/ppo@_here_
  - _self_

compare:                        # task=compare: paper fig. 7; each arm = the command + these overrides
  arms:                         # (drop one with ~train.compare.arms.<name>; add train.total_frames=N as its cap)
    reference_paper:            # the paper's comparison: only the reward differs from the baseline
      [reward=reference, env.pd.centre=standing]
    reference_ff:               # ours: actions offset from the reference's joint angles plus its static
      [reward=reference, env.pd.centre=reference_feedforward]   # support torques over kp (srbm/env/actions.py)
    reference_free:             # the baseline (train.compare.baseline): periodic reward composition
      [reward=reference_free, env.pd.centre=standing]
