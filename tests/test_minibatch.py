"""Whole-trajectory recurrent minibatches (srbm.rl.minibatch) and the masked PPO objective:
spans, masks, hidden-state starts, padded steps that contribute nothing, the KL early stop."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from env_fixtures import SYNTHETIC
from conftest import cassie_xml

from srbm.bench.synthetic_reference import SyntheticProvider
from srbm.rl.minibatch import hidden_keys, make_minibatches, trajectory_spans

torch.set_num_threads(1)


def test_trajectory_spans_split_rows_at_episode_starts():
    is_init = torch.zeros(3, 6, 1, dtype=torch.bool)
    is_init[0, [0, 4]] = True          # row 0: [0, 4) and [4, 6)
    is_init[1, 2] = True               # row 1 starts mid-episode: [0, 2) and [2, 6)
    is_init[2, 5] = True               # row 2: [0, 5) and a one-step trajectory [5, 6)
    rows, starts, lengths = trajectory_spans(is_init)
    assert rows.tolist() == [0, 0, 1, 1, 2, 2]
    assert starts.tolist() == [0, 4, 0, 2, 0, 5]
    assert lengths.tolist() == [4, 2, 2, 4, 5, 1]


@pytest.fixture(scope="module")
def setup(compose):
    """An untrained LSTM policy's 3-robot, 60-step batch with resets inside, GAE done."""
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from srbm.rl.collector import env_factory
    from srbm.rl.loss import make_loss
    from srbm.rl.models import make_models
    from srbm.rl.ppo_update import recurrent

    torch.manual_seed(0)
    cfg = compose("task=train", "train.collector.kind=single", *SYNTHETIC)
    factory = env_factory(cfg.env, cfg.reward, cfg.randomization, SyntheticProvider(), str(cassie_xml()),
                          cfg.train.model, termination_cfg=cfg.termination)
    env = factory(num_envs=3, seed=1, seed_torch=False)
    models = make_models(cfg.train.model, 44, env.action_spec_unbatched)
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        data = env.rollout(60, models.collect_policy, break_when_any_done=False)
    env.close()
    assert int(data["is_init"][:, 1:].sum()) >= 2, "the test needs resets inside the batch"
    collected_value = data["state_value"].clone()
    del data["state_value"]
    raw = data.clone()
    loss = make_loss(cfg.train.loss, models.actor, models.critic)
    with torch.no_grad(), recurrent():
        loss.advantage(data)
    return cfg, models, loss, data, collected_value, raw


def _all(batches):
    return batches.make(torch.arange(batches.count))


def test_masks_mark_exactly_each_trajectorys_steps(setup):
    _, _, _, data, _, _ = setup
    mb = make_minibatches("trajectories", data, batch_size=64, seq_len=64)
    rows, starts, lengths = trajectory_spans(data["is_init"])
    assert mb.count == len(rows) and lengths.sum() == data.numel()
    batch = _all(mb)
    assert batch.shape == (len(rows), lengths.max())
    mask = batch["mask"]
    assert mask.sum(1).tolist() == lengths.tolist()
    for k, (r, s, n) in enumerate(zip(rows, starts, lengths)):
        assert mask[k, :n].all() and not mask[k, n:].any()
        torch.testing.assert_close(batch["observation"][k, :n], data["observation"][r, s:s + n])
        torch.testing.assert_close(batch["action"][k, :n], data["action"][r, s:s + n])
        assert not batch["is_init"][k, 1:].any()                      # one trajectory per row
        assert bool(batch["is_init"][k, 0]) == bool(data["is_init"][r, s]) == (s > 0 or bool(data["is_init"][r, 0]))
    chunks = make_minibatches("chunks", data, batch_size=4, seq_len=20)
    assert chunks.count == 3 * 60 // 20 and _all(chunks)["mask"].all()


def test_recurrent_recompute_from_each_trajectorys_first_hidden_state(setup):
    """The first step of every padded sequence carries the hidden state stored at the
    trajectory's start, and log-probs / values recomputed under recurrent mode equal the
    collected ones on every real step (trajectories that begin mid-episode included)."""
    from srbm.rl.ppo_update import recurrent

    _, models, _, full, full_value, _ = setup
    data, collected_value = full[:, 20:].clone(), full_value[:, 20:]    # rows that begin mid-episode
    steps = data.shape[1]
    mb = make_minibatches("trajectories", data, batch_size=64, seq_len=64)
    rows, starts, _ = trajectory_spans(data["is_init"])
    batch = _all(mb)
    keys = hidden_keys(batch)
    assert {"actor_h", "actor_c", "critic_h", "critic_c"} <= set(keys)
    for key in keys:
        torch.testing.assert_close(batch[key][:, 0], data[key][rows, starts])
    mid = [k for k, s in enumerate(starts) if s == 0 and not bool(data["is_init"][rows[k], 0])]
    assert mid and all(float(batch["actor_h"][k, 0].abs().sum()) > 0 for k in mid)
    assert all(float(batch["actor_h"][k, 0].abs().sum()) == 0 for k, s in enumerate(starts) if s > 0)
    mask = batch["mask"]
    with torch.no_grad(), recurrent():
        logp = models.actor.get_dist(batch).log_prob(batch["action"])
        value = models.critic(batch.clone(False))["state_value"]
    torch.testing.assert_close(logp[mask], batch["action_log_prob"].reshape(mask.shape)[mask], atol=1e-4, rtol=0)
    t = torch.clamp(torch.as_tensor(starts)[:, None] + torch.arange(mask.shape[1]), max=steps - 1)
    ref_value = collected_value[torch.as_tensor(rows)[:, None].expand_as(mask), t]
    torch.testing.assert_close(value[mask], ref_value[mask], atol=1e-5, rtol=0)
    # starting such a trajectory from zeros instead gives other log-probs: the start state matters
    zeroed = batch.clone()
    for key in keys:
        zeroed[key] = torch.zeros_like(zeroed[key])
    with torch.no_grad(), recurrent():
        logp0 = models.actor.get_dist(zeroed).log_prob(zeroed["action"])
    assert not torch.allclose(logp0[mid, 0], logp[mid, 0], atol=1e-4)


def test_a_padded_step_contributes_nothing_to_the_loss(setup):
    from srbm.rl.ppo_update import recurrent

    _, models, loss, data, _, _ = setup
    mb = make_minibatches("trajectories", data, batch_size=64, seq_len=64)
    batch = _all(mb)
    mask = batch["mask"]
    assert (~mask).any(), "the test needs padding"

    def run(b):
        models.actor.zero_grad(set_to_none=True)
        models.critic.zero_grad(set_to_none=True)
        with recurrent():
            out = loss.module(b.clone())
        total = out["loss_objective"] + out["loss_critic"]
        total.backward()
        grads = [p.grad.clone() for p in list(models.actor.parameters()) + list(models.critic.parameters())
                 if p.grad is not None]
        return out, grads

    out0, g0 = run(batch)
    perturbed = batch.clone()
    pad = ~mask
    for key, value in (("observation", 7.0), ("action", 0.9), ("action_log_prob", -50.0), ("advantage", 1e3),
                       ("value_target", -1e3)):
        x = perturbed[key]
        x[pad] = value
        perturbed[key] = x
    out1, g1 = run(perturbed)
    for key in ("loss_objective", "loss_critic", "kl_approx", "clip_fraction", "explained_variance"):
        assert float(out0[key].detach()) == pytest.approx(float(out1[key].detach()), rel=1e-6, abs=1e-9), key
    for a, b in zip(g0, g1):
        torch.testing.assert_close(a, b, atol=1e-7, rtol=1e-5)
    # while a real step's data does change it
    changed = batch.clone()
    adv = changed["advantage"]
    adv[0, 0] += 5.0
    changed["advantage"] = adv
    out2, _ = run(changed)
    assert float(out2["loss_objective"].detach()) != pytest.approx(float(out0["loss_objective"].detach()), rel=1e-6)


def test_update_counts_adam_steps_and_stops_on_kl(setup, tmp_path):
    """trainer.update: one Adam step per minibatch and epoch; target_kl stops after the first
    epoch whose mean approximate KL is above it; KL, clip fraction, explained variance logged."""
    from srbm.rl.trainer import Trainer
    from srbm.tasks.rl_config import rl_run

    cfg, _, _, data, _, raw = setup
    for target, epochs in ((None, 3), (1e-12, 1)):
        c = OmegaConf.merge(cfg, {"robot": {"mjcf": str(cassie_xml())},
                                  "train": {"sgd": {"epochs": 3, "batch_size": 4, "target_kl": target},
                                            "collector": {"workers": 1, "envs_per_worker": 3}}})
        trainer = Trainer(rl_run(c), tmp_path / str(target), SyntheticProvider())
        row = trainer.update(raw.clone())
        units = len(trajectory_spans(data["is_init"])[0])
        per_epoch = -(-units // 4)
        assert row["epochs"] == epochs and row["adam_steps"] == epochs * per_epoch, (target, row)
        assert row["kl_early_stop"] == int(target is not None) and row["sgd_units"] == units
        for key in ("kl_approx", "clip_fraction", "explained_variance", "explained_variance_before"):
            assert np.isfinite(row[key]), key
        assert row["kl_approx"] >= 0 and 0 <= row["clip_fraction"] <= 1
