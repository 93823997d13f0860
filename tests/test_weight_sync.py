"""New weights reach the collectors' policies through TorchRL's WeightSyncScheme (no deprecated
weight updater): after :func:`srbm.rl.collector.sync_weights` the next batch is collected with
the new weights (and, in worker processes, without it it is not), and building, collecting and syncing raise no deprecation warning about weights.

(Importing ``torchrl.collectors`` itself warns once that TorchRL's own legacy updater classes
are deprecated, as they are defined; that happens before the collectors are built, in any
program, and is not what this checks.)
"""

from __future__ import annotations

import warnings

import pytest
import torch

import torchrl.collectors  # noqa: F401  (its import-time warnings are TorchRL's, see above)
import torchrl.weight_update  # noqa: F401

from env_fixtures import SYNTHETIC
from conftest import cassie_xml

from srbm.bench.synthetic_reference import SyntheticProvider

LOC = 0.25


def _constant_actor(models) -> None:
    """Make the actor's mean action exactly LOC whatever it sees: the last layer's weights 0,
    its bias LOC, in new storage (an in-place change of a parameter that a collector shares
    would reach the workers without any sync; this one only reaches them through the sync)."""
    last = [m for m in models.actor.modules() if isinstance(m, torch.nn.Linear)][-1]
    last.weight.data = torch.zeros_like(last.weight)
    last.bias.data = torch.full_like(last.bias, LOC)


def _factory_and_models(compose):
    """An env factory over the synthetic reference and MLP networks (seed 0)."""
    from srbm.rl.collector import env_factory
    from srbm.rl.models import make_models

    torch.manual_seed(0)
    cfg = compose("task=train", "train.model.actor.kind=mlp", "train.model.critic.kind=mlp", "randomization=none", *SYNTHETIC)
    factory = env_factory(cfg.env, cfg.reward, cfg.randomization, SyntheticProvider(), str(cassie_xml()),
                          cfg.train.model, termination_cfg=cfg.termination)
    probe = factory(num_envs=1, seed=0, seed_torch=False)
    models = make_models(cfg.train.model, 44, probe.action_spec_unbatched)
    probe.close()
    return factory, models


# single without a sync is not a case: it steps the very policy object it was given, so it
# sees new weights either way; the worker processes of multi_sync see them only when sent
@pytest.mark.parametrize("kind,sync", [("single", True), ("multi_sync", True), ("multi_sync", False)])
def test_synced_weights_collect_the_next_batch(compose, kind, sync):
    from srbm.rl.collector import make_collector, sync_weights

    factory, models = _factory_and_models(compose)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        collector = make_collector({"kind": kind, "workers": 1, "envs_per_worker": 2}, factory,
                                   models, frames_per_batch=16, seed=0)
        try:
            batches = iter(collector)
            before = next(batches)
            _constant_actor(models)
            if sync:
                sync_weights(collector, models)
            after = next(batches)
        finally:
            collector.shutdown()
    torch.set_num_threads(1)
    deprecated = [str(w.message) for w in caught
                  if issubclass(w.category, (DeprecationWarning, FutureWarning)) and "weight" in str(w.message).lower()]
    assert deprecated == []
    assert before["loc"].numel() == after["loc"].numel() == 16 * 10
    constant = torch.full_like(after["loc"], LOC)
    assert not torch.allclose(before["loc"], constant)
    assert torch.allclose(after["loc"], constant) == sync


def _log_prob_under_constant_actor(action: torch.Tensor) -> torch.Tensor:
    return torch.distributions.Normal(torch.full_like(action, LOC), 0.13).log_prob(action).sum(-1)


@pytest.mark.parametrize("sync", [True, False])
def test_lean_workers_collect_with_the_synced_weights(compose, sync):
    """The lean collector's workers load the weights of the last sync before each batch: the
    log-probabilities they store are those of the constant actor exactly when it was synced."""
    from srbm.rl.collector import make_collector, sync_weights

    factory, models = _factory_and_models(compose)
    collector = make_collector({"kind": "lean", "workers": 2, "envs_per_worker": 2}, factory, models,
                               frames_per_batch=16, seed=0)
    try:
        batches = iter(collector)
        before = next(batches).data
        _constant_actor(models)
        if sync:
            sync_weights(collector, models)
        after = next(batches).data
    finally:
        collector.shutdown()
    torch.set_num_threads(1)
    assert before["action"].shape == after["action"].shape == (4, 4, 10)
    assert not torch.allclose(before["action_log_prob"], _log_prob_under_constant_actor(before["action"]), atol=1e-4)
    assert torch.allclose(after["action_log_prob"], _log_prob_under_constant_actor(after["action"]), atol=1e-4) == sync
