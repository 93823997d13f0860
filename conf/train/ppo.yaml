# @package train
# PPO with an LSTM policy (paper §V-B, table I). Every setting, its default and its source
# ([table I] / [§V-A] for the paper's values; the rest are ours) lives once, in the schema
# srbm/rl/schema.py (TrainConfig); the loop: srbm/rl/trainer.py. This file states only what
# differs from the schema; override any setting on the command line, e.g. train.sgd.epochs=3.
defaults:
  - /schema/train/ppo@_here_
  - _self_

compare:                        # task=compare: paper fig. 7
  arm_overrides:                # what else an arm changes: the reference arm's actions are offsets
    reference: [env.pd.centre=reference_feedforward]   # from its reference's joint angles (apex's
    reference_free: []        # ref_pos + action) plus the reference's static support torques over kp
                              # (srbm/env/actions.py); the baseline has no reference to offset from
