"""Training environments and the collector of ``train.collector``.

:func:`make_train_env` (module level, so that spawned workers can pickle it) builds one batched
Cassie environment (``srbm.env.make_env``, ``num_envs`` robots in one process) wrapped with
``InitTracker`` (``"is_init"`` for the LSTMs), ``StepCounter`` (``"step_count"``: the episode
length), ``RewardSum`` (``"episode_reward"``: the undiscounted return) and the primers of the
policy's hidden states.

A collector ``kind`` is a builder in :data:`COLLECTORS` taking ``(env_factory, models,
frames_per_batch, seed)`` (``models``: :class:`srbm.rl.models.Models`) and the fields of :class:`srbm.rl.schema.CollectorConfig`:

* ``lean`` (default): :class:`srbm.rl.lean_collector.LeanCollector`, ``workers`` processes of
  ``envs_per_worker`` robots stepping the env's NumPy core and the networks' plain torch modules
  (no tensordict in the loop), weights through shared memory.
* ``multi_sync``: TorchRL ``MultiSyncCollector`` over ``workers`` processes, each stepping
  ``envs_per_worker`` robots with one batched policy call per step (TorchRL's per-call overhead
  is about a MuJoCo policy step, so robots are batched rather than given a process each).
  Workers ignore SIGINT (Ctrl-C is the trainer's to handle) and run one torch thread. New
  weights reach the workers through a ``WeightSyncScheme`` (TorchRL 0.14's replacement of the
  deprecated weight updaters): ``SharedMemWeightSyncScheme``, the policy's parameters and
  buffers (the observation normaliser's statistics too) in shared memory.
* ``single``: TorchRL ``Collector`` in this process, ``workers * envs_per_worker`` robots in one
  env (tests, debugging); it steps the trainer's own policy, so there is nothing to send.

:func:`sync_weights` is what the trainer calls after each update, whichever the kind;
:func:`batches` iterates a collector as :class:`~srbm.rl.batch.RolloutBatch` es of ``[robots, T]``
(time last), ``robots = workers * envs_per_worker``; ``workers: null`` is one per usable core
(:func:`usable_cores`).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import os
import signal
from typing import Any, Callable

import numpy as np
import torch
from torchrl.envs import Compose, InitTracker, RewardSum, StepCounter, TransformedEnv

from srbm.registry import Registry

COLLECTORS: Registry[Callable[..., Any]] = Registry("collector kind")


def worker_seed(seed: int, *stream: int) -> int:
    """A 32-bit seed for the stream ``(seed, *stream)`` (independent streams per worker/restart)."""
    return int(np.random.SeedSequence([int(seed), *map(int, stream)]).generate_state(1)[0])


def make_train_env(env_cfg: dict, reward_cfg: dict, randomization_cfg: dict, provider, mjcf: str | None,
                   model_cfg: dict, num_envs: int, seed: int, seed_torch: bool = True,
                   termination_cfg: dict | None = None):
    """One batched training environment (see the module docstring)."""
    torch.set_num_threads(1)
    if seed_torch:   # the policy samples its actions in this process: seed it
        torch.manual_seed(seed)
    from srbm.env import make_env
    from srbm.rl.models import make_models, primers

    base = make_env(env_cfg, reward_cfg, randomization_cfg, provider, mjcf=mjcf, num_envs=num_envs,
                    seed=seed, termination_cfg=termination_cfg)
    transforms = [InitTracker(), StepCounter(), RewardSum()]
    prim = primers(make_models(model_cfg, base.observation_spec["observation"].shape[-1], base.action_spec))
    if prim is not None:
        transforms.append(prim)
    return TransformedEnv(base, Compose(*transforms))


def usable_cores() -> int:
    """The CPU cores this process may run on (its affinity mask; ``os.cpu_count()`` elsewhere)."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:   # not on Linux
        return max(os.cpu_count() or 1, 1)


def worker_count(collector_cfg) -> int:
    """``collector.workers``, or one per usable core where it is null."""
    workers = _field(collector_cfg, "workers")
    return usable_cores() if workers is None else int(workers)


def _field(cfg, name: str):
    return cfg.get(name) if isinstance(cfg, dict) else getattr(cfg, name)


@COLLECTORS.register("lean")
def lean(env_factory: Callable[..., Any], models, frames_per_batch: int, seed: int, *,
         workers: int = 2, envs_per_worker: int = 16, critic_in_collection: bool = False):
    """``workers`` processes of ``envs_per_worker`` robots without tensordicts in the loop."""
    from srbm.rl.lean_collector import LeanCollector

    return LeanCollector(env_factory, copy.deepcopy(models), frames_per_batch,
                         [worker_seed(seed, w) for w in range(int(workers))], envs_per_worker=int(envs_per_worker),
                         step_critic=bool(critic_in_collection))


def _worker_init() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    torch.set_num_threads(1)


@COLLECTORS.register("multi_sync")
def multi_sync(env_factory: Callable[..., Any], models, frames_per_batch: int, seed: int, *,
               workers: int = 2, envs_per_worker: int = 16, critic_in_collection: bool = True):
    """``workers`` processes of ``envs_per_worker`` robots; ``env_factory(num_envs=, seed=)``.
    ``critic_in_collection`` is ignored: TorchRL's collectors run the whole collect policy."""
    from torchrl.collectors import MultiSyncCollector

    workers = int(workers)
    kwargs = [{"num_envs": int(envs_per_worker), "seed": worker_seed(seed, w)} for w in range(workers)]
    from torchrl.weight_update import SharedMemWeightSyncScheme

    return MultiSyncCollector(
        [env_factory] * workers, models.collect_policy, frames_per_batch=int(frames_per_batch), total_frames=-1,
        create_env_kwargs=kwargs, init_fn=_worker_init, num_threads=1, cat_results="stack",
        weight_sync_schemes={"policy": SharedMemWeightSyncScheme()})


@COLLECTORS.register("single")
def single(env_factory: Callable[..., Any], models, frames_per_batch: int, seed: int, *,
           workers: int = 1, envs_per_worker: int = 16, critic_in_collection: bool = True):
    """One env of ``workers * envs_per_worker`` robots in this process (``critic_in_collection``
    ignored, as for ``multi_sync``)."""
    from torchrl.collectors import Collector

    env = env_factory(num_envs=int(workers) * int(envs_per_worker), seed=worker_seed(seed, 0), seed_torch=False)
    return Collector(env, models.collect_policy, frames_per_batch=int(frames_per_batch), total_frames=-1)


def make_collector(collector_cfg, env_factory, models, frames_per_batch: int, seed: int):
    """The collector of ``collector_cfg`` (a :class:`~srbm.rl.schema.CollectorConfig` or a mapping
    of its fields) over the networks ``models``."""
    cfg = dataclasses.asdict(collector_cfg) if dataclasses.is_dataclass(collector_cfg) else dict(collector_cfg)
    kwargs = {k: v for k, v in cfg.items() if k != "kind"}
    kwargs["workers"] = worker_count(cfg)
    return COLLECTORS.get(str(cfg["kind"]))(env_factory, models, frames_per_batch, seed, **kwargs)


def batches(collector, models):
    """The collector's batches as :class:`~srbm.rl.batch.RolloutBatch` es."""
    from srbm.rl.batch import RolloutBatch, from_torchrl

    keys = [k for core in (models.actor_core, models.critic_core) for k in core.state_keys]
    for batch in collector:
        yield batch if isinstance(batch, RolloutBatch) else from_torchrl(batch, keys)


def carry_states(collector, models, batch) -> None:
    """Hand a collector that does not step the critic the critic's state at the end of ``batch``
    (where the next batch continues a trajectory), from the critic that collected it: call it
    after the batch arrives and before the update changes the critic."""
    if getattr(collector, "steps_critic", True) or not models.critic_core.recurrent:
        return
    from srbm.rl.grouped_update import final_states

    collector.set_initial_states(final_states(models.critic_core, models.obs_norm, batch))


def sync_weights(collector, models) -> None:
    """Send the networks' current parameters and buffers to the collector's copies of them
    (shared memory for ``lean``; the weight-sync scheme for ``multi_sync``; a ``single``
    collector copies them into its own)."""
    from tensordict import TensorDict

    if getattr(collector, "takes_models", False):      # the lean collector
        collector.update_policy_weights_(models)
    else:
        collector.update_policy_weights_(TensorDict.from_module(models.collect_policy))


def env_factory(env_cfg, reward_cfg, randomization_cfg, provider, mjcf, model_cfg,
                termination_cfg=None) -> Callable[..., Any]:
    """A picklable ``(num_envs=, seed=) -> env`` over the (plain) configs (``termination_cfg``
    None: the default terminations)."""
    return functools.partial(make_train_env, env_cfg, reward_cfg, randomization_cfg, provider,
                             None if mjcf is None else str(mjcf), model_cfg, termination_cfg=termination_cfg)


def robots(collector_cfg) -> int:
    """Robots of a collector config: ``workers * envs_per_worker``."""
    return worker_count(collector_cfg) * int(_field(collector_cfg, "envs_per_worker"))
