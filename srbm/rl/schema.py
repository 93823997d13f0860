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
    """One network (actor or critic): ``kind`` in :data:`srbm.rl.models.NETWORKS`."""

    kind: str = "lstm"              # lstm | mlp
    hidden_size: int = 128          # lstm: units per recurrent layer
    num_layers: int = 2             # lstm: stacked recurrent layers
    cells: list[int] = field(default_factory=list)   # lstm: MLP head after the LSTM; mlp: hidden layers
    activation: str = "tanh"        # tanh | relu | elu (MLP layers)


@dataclass
class ModelConfig:
    actor: NetworkConfig = field(default_factory=NetworkConfig)
    critic: NetworkConfig = field(default_factory=NetworkConfig)
    obs_norm: bool = True           # running mean / std of the observation in front of both networks
    obs_norm_clip: float = 10.0     # normalised observations are clipped to +- this
    distribution: str = "normal"    # normal (clipped by the env) | tanh_normal (srbm.rl.models.DISTRIBUTIONS)
    std: float = 0.13               # action std, state independent (its initial value if learned)
    learn_std: bool = False         # learn the std (from `std`) or keep it fixed
    min_std: float = 1.0e-3


@dataclass
class LossConfig:
    """:data:`srbm.rl.loss.LOSSES` arguments (``clip_ppo``: TorchRL ``ClipPPOLoss`` + ``GAE``)."""

    kind: str = "clip_ppo"
    gamma: float = 0.95
    lmbda: float = 0.95
    clip_epsilon: float = 0.2
    entropy_coeff: float = 0.0
    critic_coeff: float = 1.0
    loss_critic_type: str = "l2"
    normalize_advantage: bool = True


@dataclass
class OptimConfig:
    """:func:`srbm.rl.loss.make_optimizer` arguments: one Adam, a parameter group per network."""

    actor_lr: float = 3.0e-4
    critic_lr: float = 3.0e-4
    eps: float = 1.0e-6
    max_grad_norm: Optional[float] = 0.05   # gradient-norm clip, per network; null: none


@dataclass
class SGDConfig:
    epochs: int = 5
    minibatch: str = "trajectories"  # trajectories | chunks (srbm.rl.minibatch.MINIBATCHES)
    batch_size: int = 64            # trajectories (or chunks) per minibatch
    seq_len: int = 64               # chunks: steps per chunk; both: steps per robot are a multiple of it
    target_kl: Optional[float] = None   # stop the epochs once an epoch's mean approximate KL exceeds this
    threads: int = 1                # torch threads for the update (the collector's workers wait meanwhile)


@dataclass
class CollectorConfig:
    """:data:`srbm.rl.collector.COLLECTORS` arguments."""

    kind: str = "multi_sync"        # multi_sync (worker processes) | single (in this process)
    workers: int = 2                # worker processes (multi_sync)
    envs_per_worker: int = 16       # robots simulated in one batched env per process


@dataclass
class EvalConfig:
    every: int = 10                 # evaluation rollout (Rerun recording) every N iterations; 0: only at the end
    speeds: list[float] = field(default_factory=lambda: [1.0, 2.0, 3.0])   # task=eval without `speed=`
    steps: int = 250                # policy steps per rollout / episode
    episodes: int = 10              # randomized episodes per speed (training start states + randomization)
    randomize: bool = False         # apply the `randomization` group to the recorded rollout
    side_offset: float = 1.0        # m: the reference is drawn this far to the robot's left
    record: bool = True             # write Rerun recordings


@dataclass
class StableConfig:
    """When is a gait "stable" (paper fig. 7: the mean episode length at the maximum)."""

    fraction: float = 0.98          # mean episode length >= fraction * episode_steps ...
    consecutive: int = 3            # ... for this many iterations in a row


@dataclass
class CompareConfig:
    """``task=compare``: reference-based vs reference-free, same seeds and budget."""

    rewards: list[str] = field(default_factory=lambda: ["reference", "reference_free"])
    seeds: list[int] = field(default_factory=lambda: [0, 1, 2])
    # overrides each arm adds to its training command, after the command's own (reward -> list)
    arm_overrides: dict[str, list[str]] = field(default_factory=dict)
    stable: StableConfig = field(default_factory=StableConfig)


@dataclass
class TrainConfig:
    name: str = "ppo"
    total_frames: int = 30_000_000          # environment steps of the whole run (the budget)
    frames_per_iteration: int = 50_000      # paper table I "sample size"; rounded up to whole sequences
    model: ModelConfig = field(default_factory=ModelConfig)
    loss: LossConfig = field(default_factory=LossConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)
    sgd: SGDConfig = field(default_factory=SGDConfig)
    collector: CollectorConfig = field(default_factory=CollectorConfig)
    checkpoint_every: int = 5               # iterations (and always at the end / on Ctrl-C)
    resume: Optional[str] = None            # checkpoint file or run directory to continue
    ablate_terms: list[str] = field(default_factory=list)   # reward terms whose weight is set to 0
    progress: bool = True                   # progress bar with ETA (stderr)
    rerun: bool = True                      # per-iteration scalars to metrics.rrd
    eval: EvalConfig = field(default_factory=EvalConfig)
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


def register_train_schemas(cs: ConfigStore) -> None:
    """Store :class:`TrainConfig` as ``schema/train/ppo``."""
    cs.store(group="schema/train", name="ppo", node=TrainConfig)
