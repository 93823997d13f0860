"""One PPO update over a collected batch, and the batch's episode statistics.

:func:`ppo_update` runs the engine of ``train.sgd.engine`` (:data:`UPDATE_ENGINES`) on a
:class:`~srbm.rl.batch.RolloutBatch`:

* ``grouped`` (default; :mod:`srbm.rl.grouped_update`): the same algorithm over length-grouped
  trajectories with the actor and the critic on two threads; any collector kind.
* ``torchrl`` (below; the reference implementation the grouped engine is tested against):
  TorchRL's ``GAE`` with the recurrent critic and ``LSTMModule`` in recurrent mode over padded
  tensordict minibatches; needs a TorchRL collector (``multi_sync`` or ``single``), whose batches
  keep every step's recurrent state, and is the engine for ``train.sgd.minibatch=chunks``.

The ``torchrl`` engine: GAE over the whole ``[robots, T]`` batch under ``set_recurrent_mode(True)``
(values of the recurrent critic from the hidden states stored during collection), then up to
``sgd.epochs`` passes over shuffled minibatches (:mod:`srbm.rl.minibatch`: whole trajectories
or chunks), each a masked clipped-PPO step (:class:`srbm.rl.loss.MaskedClipPPO`) under
recurrent mode; with ``sgd.target_kl`` the passes stop after an epoch whose mean approximate KL
exceeds it. Then the observation normaliser takes in the batch (after the update, so that every
update sees the statistics its data were collected with).

:func:`episode_stats`: the episodes that ended in the batch (length, return, why they ended)
and each reward term's mean contribution per step.
"""

from __future__ import annotations

import math
import time
from typing import Any

import torch
from torchrl.modules import set_recurrent_mode

from srbm.errors import ConfigError
from srbm.rl.batch import RolloutBatch, from_torchrl
from srbm.registry import Registry
from srbm.rl.grouped_update import grouped_update
from srbm.rl.loss import explained_variance
from srbm.rl.minibatch import make_minibatches
from srbm.rl.update_epochs import batch_metrics, run_epochs

UPDATE_ENGINES: Registry = Registry("update engine")
UPDATE_ENGINES.register("grouped")(grouped_update)



def recurrent():
    """Context under which LSTM modules process ``[batch, time]`` sequences."""
    return set_recurrent_mode(True)


def episode_stats(data, term_names, termination_reasons) -> dict[str, Any]:
    """Episode lengths and returns of the batch's finished episodes, per-step reward terms and
    the fraction of finished episodes each termination reason ended (``truncated``: the limit)."""
    nxt = (data.data if isinstance(data, RolloutBatch) else data)["next"]
    done = nxt["done"].reshape(-1)
    lengths = nxt["step_count"].reshape(-1)[done].double()
    returns = nxt["episode_reward"].reshape(-1)[done].double()
    reasons = nxt["termination_reason"].reshape(-1)[done]
    row: dict[str, Any] = {
        "mean_episode_length": float(lengths.mean()) if lengths.numel() else math.nan,
        "mean_return": float(returns.mean()) if returns.numel() else math.nan,
        "episodes": int(done.sum()),
        "mean_reward": float(nxt["reward"].double().mean()),
    }
    for name in term_names:
        row[f"reward_{name}"] = float(nxt["reward_terms", name].double().mean())
    n = max(int(done.sum()), 1)
    for code, name in enumerate(termination_reasons):
        key = "truncated" if name == "none" else name
        row[f"terminated_{key}"] = float((reasons == code).sum()) / n
    return row


def ppo_update(models, loss, optim, batch, sgd) -> dict[str, Any]:
    """GAE, then the minibatch PPO passes over ``batch`` by the engine ``sgd.engine`` (see the
    module docstring); ``sgd`` is a :class:`srbm.rl.schema.SGDConfig`. Returns the iteration's
    optimisation metrics. A TorchRL tensordict (every step's recurrent state) is taken as well."""
    if not isinstance(batch, RolloutBatch):
        batch = from_torchrl(batch, [k for c in (models.actor_core, models.critic_core) for k in c.state_keys])
    return UPDATE_ENGINES.get(str(sgd.engine))(models, loss, optim, batch, sgd)


@UPDATE_ENGINES.register("torchrl")
def torchrl_update(models, loss, optim, batch, sgd) -> dict[str, Any]:
    """The ``torchrl`` engine (see the module docstring)."""
    if batch.torchrl is None:
        raise ConfigError("train.sgd.engine=torchrl needs a TorchRL collector's batch "
                          "(train.collector.kind=multi_sync or single)")
    data = batch.torchrl.reshape(-1, batch.torchrl.shape[-1])   # [robots, T]
    if "state_value" in data.keys():     # the collection policy's value: recomputed below
        del data["state_value"]
    start = time.perf_counter()
    with torch.no_grad(), recurrent():
        loss.advantage(data)
    gae_s = time.perf_counter() - start
    row: dict[str, Any] = {"explained_variance_before": float(explained_variance(
        data["state_value"].reshape(-1), data["value_target"].reshape(-1)))}
    batches = make_minibatches(sgd.minibatch, data, batch_size=int(sgd.batch_size), seq_len=int(sgd.seq_len))

    def step(minibatch):
        with recurrent():
            out = loss.module(minibatch)
        total = sum(out[k] for k in ("loss_objective", "loss_critic", "loss_entropy") if k in out.keys())
        total.backward()
        return out

    row.update(run_epochs(sgd, batches.epoch, step, optim))
    row.update(batch_metrics(models, data))
    row["sgd_units"] = batches.count          # trajectories (or chunks) in the batch
    row["padding_fraction"] = batches.padding_fraction
    row["gae_s"] = gae_s
    return row
