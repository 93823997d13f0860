# @package train
# PPO with an LSTM policy (paper §V-B, table I). Schema: srbm/rl/schema.py; the loop:
# srbm/rl/trainer.py. Paper values are marked [table I] / [§V-A]; the rest are ours.
defaults:
  - /schema/train/ppo@_here_
  - _self_

name: ppo
total_frames: 30_000_000        # the run's budget in environment steps (fig. 7 spans ~2.5e7)
frames_per_iteration: 50_000    # [table I] "sample size"; rounded up to whole sequences (51 200 here)

model:
  actor:                        # [§V-A] LSTM, two layers of 128 units, linear output (10 PD set-points)
    kind: lstm
    hidden_size: 128
    num_layers: 2
    cells: []                   # hidden layers of an MLP head after the LSTM (none)
    activation: tanh
  critic:                       # the same shape (the paper does not describe the critic)
    kind: lstm
    hidden_size: 128
    num_layers: 2
    cells: []
    activation: tanh
  obs_norm: true                # running mean / std of the observation, shared by both networks
  obs_norm_clip: 10.0
  # Action parametrisation: the actor's linear output is the mean of a diagonal Gaussian over the
  # 10 actions; the env clips a sample to [-1, 1] and sets the PD targets q_nominal + action_scale * a
  # (env.pd.action_scale rad per unit). osudrl/roadrunner: fixed std 0.13, no squashing.
  distribution: normal          # normal | tanh_normal (squashed into [-1, 1]; std is then pre-tanh)
  std: 0.13                     # state-independent action std (roadrunner); the initial value if learned
  learn_std: false              # true: learned (the earlier default here: tanh_normal, std 0.3, learned)
  min_std: 0.001

loss:                           # ClipPPOLoss + GAE
  kind: clip_ppo
  gamma: 0.95                   # [table I] discount ("Adam discount")
  lmbda: 0.95                   # GAE lambda
  clip_epsilon: 0.2             # PPO ratio clip; see optim.max_grad_norm for table I's 0.05
  entropy_coeff: 0.0
  critic_coeff: 1.0
  loss_critic_type: l2
  normalize_advantage: true     # per minibatch

optim:                          # one Adam, a parameter group per network
  actor_lr: 3.0e-4              # [table I]
  critic_lr: 3.0e-4             # [table I]
  eps: 1.0e-6                   # [table I] Adam epsilon
  max_grad_norm: 0.05           # [table I] "gradient update clipping" (per network). The other
                                # reading, a PPO clip of 0.05: loss.clip_epsilon=0.05 optim.max_grad_norm=null

sgd:                            # the minibatch passes of each iteration (srbm/rl/minibatch.py)
  epochs: 5                     # [table I]
  minibatch: trajectories       # trajectories: whole trajectories, padded and masked, LSTM state from
                                # each one's start (apex rl/algos/ppo.py) | chunks: seq_len-step pieces
  batch_size: 64                # [table I] minibatch size: 64 trajectories (or chunks)
  seq_len: 64                   # chunks: steps per piece; the steps per robot are a multiple of it
  target_kl: null               # e.g. 0.02: stop the epochs once an epoch's mean approximate KL exceeds it

collector:
  kind: multi_sync              # multi_sync: worker processes | single: in this process
  workers: 2                    # processes (one per core)
  envs_per_worker: 16           # robots batched in each process (one policy call per step)

checkpoint_every: 5             # iterations; also at the end and on Ctrl-C
resume: null                    # a checkpoint.pt or a run directory to continue from
ablate_terms: []                # reward terms whose weight is set to 0 (sweeps/ablation_rewards.yaml)
progress: true                  # progress bar with ETA on stderr
rerun: true                     # per-iteration scalars to metrics.rrd

eval:
  every: 10                     # evaluation rollout (recorded) every N iterations; 0: only at the end; -1: never
  speeds: [1.0, 2.0, 3.0]       # task=eval without speed=...; training evaluates the middle one
  steps: 250                    # policy steps per rollout / episode
  episodes: 10                  # randomized episodes per speed (training start states, `randomization`,
                                # deterministic actions): summary.json results[i] are their statistics
  randomize: false              # the recorded deterministic rollout (phase 0): randomization on?
  side_offset: 1.0              # m: the reference is drawn beside the robot
  record: true

compare:                        # task=compare: paper fig. 7
  rewards: [reference, reference_free]
  seeds: [0, 1, 2]
  arm_overrides:                # what else an arm changes: the reference arm's actions are offsets
    reference: [env.pd.centre=reference]      # from its reference's joint angles (apex's ref_pos +
    reference_free: []                        # action); the baseline has no reference to offset from
  stable:                       # "stable gait": mean episode length >= fraction * 250 ...
    fraction: 0.98
    consecutive: 3              # ... for this many iterations in a row
