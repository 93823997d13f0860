"""Dataclass schemas of the ``train`` config group (``conf/train/ppo.yaml`` extends them).

``register_train_schemas(cs)`` stores :class:`TrainConfig` as ``schema/train/ppo``; the YAML
extends it with ``defaults: [/schema/train/ppo@_here_, _self_]``, so a misspelt key under
``train.`` fails while Hydra composes the config.

The sub-configs of the three builders (``train.model.actor`` / ``train.model.critic``,
``train.loss``, ``train.collector``) are exactly the keyword arguments of the builder that their
``kind`` selects in :data:`srbm.rl.models.NETWORKS`, :data:`srbm.rl.loss.LOSSES` and
:data:`srbm.rl.collector.COLLECTORS` (plus ``kind``); ``tests/test_train.py`` checks that.
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass, field
from typing import Any, Mapping, Optional

from hydra.core.config_store import ConfigStore


@dataclass
class NetworkConfig:
    """One network (actor or critic): ``kind`` in :data:`srbm.rl.models.NETWORKS`. The default is
    the paper's policy [§V-A]: an LSTM of two layers of 128 units with a linear output (the 10 PD
    set-points); the critic has the same shape (the paper does not describe the critic)."""

    kind: str = "lstm"              # [§V-A] lstm | mlp
    hidden_size: int = 128          # [§V-A] lstm: units per recurrent layer
    num_layers: int = 2             # [§V-A] lstm: stacked recurrent layers
    cells: list[int] = field(default_factory=list)   # lstm: hidden layers of an MLP head after the LSTM
                                                     # (none: a linear output); mlp: the hidden layers
    activation: str = "tanh"        # tanh | relu | elu (MLP layers)


@dataclass
class ModelConfig:
    """Actor, critic and the action distribution.

    Action parametrisation: the actor's linear output is the mean of a diagonal Gaussian over the
    10 actions; the env clips a sample to [-1, 1] and sets the PD targets
    ``centre + action_scale * a`` (``env.pd.centre``: standing | reference, srbm/env/actions.py;
    ``env.pd.action_scale`` rad per unit). As osudrl/roadrunner: a fixed std of 0.13, no squashing.
    """

    actor: NetworkConfig = field(default_factory=NetworkConfig)    # [§V-A]
    critic: NetworkConfig = field(default_factory=NetworkConfig)   # the actor's shape (ours)
    obs_norm: bool = True           # running mean / std of the observation, shared by both networks
    obs_norm_clip: float = 10.0     # normalised observations are clipped to +- this
    distribution: str = "normal"    # normal (clipped by the env) | tanh_normal (squashed into [-1, 1];
                                    # std is then pre-tanh) (srbm.rl.models.DISTRIBUTIONS)
    std: float = 0.13               # state-independent action std (roadrunner); its initial value if learned
    learn_std: bool = False         # true: learned from `std` (the earlier default here: tanh_normal,
                                    # std 0.3, learned)
    min_std: float = 1.0e-3


@dataclass
class LossConfig:
    """:data:`srbm.rl.loss.LOSSES` arguments (``clip_ppo``: :class:`srbm.rl.loss.MaskedClipPPO`, the
    clipped surrogate over the valid steps of padded sequences, with TorchRL's ``GAE``)."""

    kind: str = "clip_ppo"
    gamma: float = 0.95             # [table I] discount ("Adam discount")
    lmbda: float = 0.95             # GAE lambda (not in the paper)
    clip_epsilon: float = 0.2       # PPO ratio clip; see optim.max_grad_norm for table I's 0.05
    entropy_coeff: float = 0.0
    critic_coeff: float = 1.0
    loss_critic_type: str = "l2"
    normalize_advantage: bool = True   # per minibatch


@dataclass
class OptimConfig:
    """:func:`srbm.rl.loss.make_optimizer` arguments: one Adam, a parameter group per network."""

    actor_lr: float = 3.0e-4        # [table I]
    critic_lr: float = 3.0e-4       # [table I]
    eps: float = 1.0e-6             # [table I] Adam epsilon
    # [table I] "gradient update clipping", read as a gradient-norm clip per network; null: none.
    # The other reading, a PPO ratio clip of 0.05: loss.clip_epsilon=0.05 optim.max_grad_norm=null
    max_grad_norm: Optional[float] = 0.05


@dataclass
class SGDConfig:
    """The minibatch passes of each iteration (srbm/rl/minibatch.py)."""

    epochs: int = 5                 # [table I]
    # trajectories: whole trajectories, padded and masked, each LSTM state from its trajectory's
    # start (osudrl/apex rl/algos/ppo.py) | chunks: seq_len-step pieces (srbm.rl.minibatch.MINIBATCHES)
    minibatch: str = "trajectories"
    batch_size: int = 64            # [table I] minibatch size: 64 trajectories (or chunks)
    seq_len: int = 64               # chunks: steps per piece; both: the steps per robot are a multiple of it
    target_kl: Optional[float] = None   # e.g. 0.02: stop the epochs once an epoch's mean approximate KL exceeds it
    threads: int = 1                # torch intra-op threads for the update (the collector's workers wait meanwhile)
    # grouped: trajectories sorted by length in groups of group_size, each padded to its own longest
    # (srbm/rl/grouped_update.py) | torchrl: TorchRL's GAE and LSTMModule over padded minibatches, the
    # reference implementation (needs collector.kind=multi_sync or single; the engine for chunks)
    engine: str = "grouped"
    group_size: int = 16            # grouped: trajectories per LSTM call (CPU LSTMs cost the same per step at 16 as at 64)
    parallel_networks: bool = True  # grouped: the critic's pass and backward on a second thread beside the actor's


@dataclass
class CollectorConfig:
    """:data:`srbm.rl.collector.COLLECTORS` arguments."""

    # lean: worker processes stepping the env's NumPy core and the networks' plain torch modules
    # (srbm/rl/lean_collector.py) | multi_sync: TorchRL's MultiSyncCollector | single: TorchRL's
    # Collector in this process
    kind: str = "lean"
    workers: Optional[int] = None   # worker processes (lean, multi_sync); null: one per usable core
    envs_per_worker: int = 16       # robots batched in one env per process (one policy call per step)
    # lean: the workers step the critic too (true), or the update's pass over each batch gives the
    # critic's state where a trajectory crosses into the next batch (false: the same state to
    # rounding, one network less per step; srbm.rl.grouped_update.final_states). TorchRL's
    # collectors always step it.
    critic_in_collection: bool = False


@dataclass
class EvalConfig:
    every: int = 10                 # evaluation rollout (recorded) every N iterations; 0: only at the end; -1: never
    speeds: list[float] = field(default_factory=lambda: [1.0, 2.0, 3.0])   # task=eval without `speed=`;
                                                                           # training evaluates the middle one
    steps: int = 250                # policy steps per rollout / episode
    # randomized episodes per speed (training start states, the `randomization` group,
    # deterministic actions): summary.json results[i] are their statistics
    episodes: int = 10
    randomize: bool = False         # the recorded deterministic rollout (phase 0): randomization on?
    # task=eval only: a command schedule for its rollout and episodes (srbm/env/schedule.py), e.g.
    # [{at: 1.0, turn: 90}, {at: 6.0, speed: 1.0}]: turns and speed steps at episode times
    commands: list[Any] = field(default_factory=list)
    side_offset: float = 1.0        # m: the reference is drawn this far to the robot's left
    record: bool = True             # write Rerun recordings


@dataclass
class StabilityConfig:
    """The evaluation criterion of a stable gait (srbm/rl/stability.py): every `every_env_steps`
    the deterministic policy runs `episodes` randomized episodes at each speed on the training
    sim; stable once `consecutive` evaluations in a row have pooled survival >= `survival`."""

    every_env_steps: int = 1_000_000   # 0: never
    speeds: Optional[list[float]] = None   # null: `count` speeds evenly over the commanded range
    count: int = 8
    episodes: int = 5
    steps: int = 250
    survival: float = 0.95
    consecutive: int = 2
    at_start: bool = False          # also evaluate before the first iteration (a resumed arm's starting point)


@dataclass
class StableConfig:
    """When is a gait "stable" (paper fig. 7: the mean episode length at the maximum)."""

    fraction: float = 0.98          # mean episode length >= fraction * episode_steps (250) ...
    consecutive: int = 3            # ... for this many iterations in a row


@dataclass
class CompareConfig:
    """``task=compare`` (paper fig. 7): reference-based vs reference-free, same seeds and budget."""

    # arm name -> the overrides that make it (after the command's own); conf/train/ppo.yaml lists the
    # paper's three; an arm's `train.total_frames=` is its own cap
    arms: dict[str, list[str]] = field(default_factory=dict)
    baseline: str = "reference_free"   # the ratios are its steps to stable over each other arm's
    seeds: list[int] = field(default_factory=lambda: [0])
    stable: StableConfig = field(default_factory=StableConfig)


@dataclass
class TrainConfig:
    """PPO with an LSTM policy (paper §V-B, table I). Paper values are marked [table I] / [§V-A]
    on their fields; the rest are ours. The loop: srbm/rl/trainer.py."""

    name: str = "ppo"
    total_frames: int = 30_000_000          # the run's budget in environment steps (fig. 7 spans ~2.5e7)
    frames_per_iteration: int = 50_000      # [table I] "sample size"; rounded up to whole sequences
                                            # (51 200 with 2 x 16 robots)
    model: ModelConfig = field(default_factory=ModelConfig)
    loss: LossConfig = field(default_factory=LossConfig)        # MaskedClipPPO + GAE
    optim: OptimConfig = field(default_factory=OptimConfig)     # one Adam, a parameter group per network
    sgd: SGDConfig = field(default_factory=SGDConfig)
    collector: CollectorConfig = field(default_factory=CollectorConfig)
    checkpoint_every: int = 5               # iterations; also at the end and on Ctrl-C
    resume: Optional[str] = None            # a checkpoint.pt or a run directory to continue from
    init_from: Optional[str] = None         # a checkpoint, run directory or published policy whose
                                            # networks start this run (fine-tuning: the reward,
                                            # env and terminations may differ; fresh Adam;
                                            # the step and iteration counters continue)
    ablate_terms: list[str] = field(default_factory=list)   # reward terms whose weight is set to 0
                                                            # (sweeps/ablation_rewards.yaml)
    progress: bool = True                   # progress bar with ETA (stderr)
    rerun: bool = True                      # per-iteration scalars to metrics.rrd
    eval: EvalConfig = field(default_factory=EvalConfig)
    stability: StabilityConfig = field(default_factory=StabilityConfig)
    compare: CompareConfig = field(default_factory=CompareConfig)


def from_plain(cls, data: Mapping[str, Any]):
    """An instance of the dataclass ``cls`` from plain ``data`` (nested dataclasses from nested
    dicts; a missing field keeps its default; a key the schema lacks is an error)."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    extra = sorted(set(data) - names)
    if extra:
        raise ValueError(f"{cls.__name__} has no field {extra[0]!r}")
    kwargs = {}
    for name, value in data.items():
        kind = hints[name]
        kwargs[name] = from_plain(kind, value) if dataclasses.is_dataclass(kind) and isinstance(value, Mapping) \
            else value
    return cls(**kwargs)


@dataclass
class RobustnessConfig:
    """``task=robustness`` (srbm/rl/robustness.py): every scenario x every speed, ``episodes``
    randomized episodes of ``steps`` policy steps. A scenario is ``{terms, grid}``: event terms
    added to the randomization group and a grid of their params (conf/robustness/default.yaml)."""

    speeds: list[float] = field(default_factory=lambda: [0.5, 1.0, 2.0, 3.0])
    episodes: int = 10
    steps: int = 250                # policy steps per episode (40 Hz: 6.25 s)
    # evaluation seeds (each draws its own randomization and start states); null: the run's seed
    seeds: Optional[list[int]] = None
    # a Rerun recording of one episode (robot 0, the first seed) per variant at the fastest speed:
    # recordings/<variant>.rrd with the push drawn as an arrow and the terrain as a mesh
    record: bool = True
    scenarios: dict[str, Any] = field(default_factory=dict)


def register_train_schemas(cs: ConfigStore) -> None:
    """Store :class:`TrainConfig` as ``schema/train/ppo`` and :class:`RobustnessConfig` as
    ``schema/robustness/robustness``."""
    cs.store(group="schema/train", name="ppo", node=TrainConfig)
    cs.store(group="schema/robustness", name="robustness", node=RobustnessConfig)
