"""The lean collector and the grouped update are the same algorithm as the TorchRL path.

* Collection: the lean worker loop (:class:`srbm.rl.lean_collector.Rollout`) and TorchRL's
  ``Collector`` over the same environment (paper randomization, episodes ending and resetting
  inside the batch, two batches so that recurrent states carry over), the same seeds and the
  same torch RNG state give the same steps. Observations may differ by float32 rounding
  (tolerance 1e-5 absolute); every flag, count and reason must be equal.
* Update: the ``grouped`` engine and the ``torchrl`` engine (TorchRL's GAE and LSTMModule over
  padded minibatches) on one fixed batch, with an optimizer that records each minibatch's
  gradients and leaves the parameters alone: the same minibatches, losses and gradients to
  1e-5 relative.
"""

from __future__ import annotations

import copy
import dataclasses

import pytest
import torch

from env_fixtures import SYNTHETIC
from conftest import cassie_xml

from srbm.bench.synthetic_reference import SyntheticProvider

ROBOTS, STEPS = 4, 60


@pytest.fixture(scope="module")
def setup():
    from srbm.config import compose
    from srbm.rl.collector import env_factory
    from srbm.rl.models import make_models

    cfg = compose(["task=train", "randomization=paper", *SYNTHETIC])
    factory = env_factory(cfg.env, cfg.reward, cfg.randomization, SyntheticProvider(), str(cassie_xml()),
                          cfg.train.model, termination_cfg=cfg.termination)
    probe = factory(num_envs=1, seed=0, seed_torch=False)
    torch.manual_seed(3)
    models = make_models(cfg.train.model, 44, probe.action_spec_unbatched)
    probe.close()
    return cfg, factory, models


def _torchrl_batches(factory, models, seed: int, n: int):
    from torchrl.collectors import Collector

    env = factory(num_envs=ROBOTS, seed=seed, seed_torch=False)
    collector = Collector(env, models.collect_policy, frames_per_batch=ROBOTS * STEPS, total_frames=-1)
    torch.manual_seed(seed)
    out = []
    try:
        for batch in collector:
            out.append(batch.clone())
            if len(out) == n:
                break
    finally:
        collector.shutdown()
        torch.set_num_threads(1)
    return out


def _lean_batches(factory, models, seed: int, n: int, step_critic: bool = True):
    from srbm.rl.lean_collector import Rollout, allocate, join

    env = factory(num_envs=ROBOTS, seed=seed, seed_torch=False).base_env
    rollout = Rollout(env, models, seed, step_critic)
    buf = allocate(ROBOTS, STEPS, 44, 10, env.rewards.names, rollout.state_shapes())
    out = []
    for _ in range(n):
        rollout.collect(buf, STEPS)
        out.append(join([buf]))
    return out


def test_lean_rollout_gives_the_torchrl_collectors_steps(setup):
    cfg, factory, models = setup
    old = _torchrl_batches(factory, models, seed=11, n=2)
    new = _lean_batches(factory, models, seed=11, n=2)
    ended = 0
    for o, n in zip(old, new):
        d = n.data
        ended += int(d["next", "done"].sum())
        for key in ("is_init", ("next", "done"), ("next", "terminated"), ("next", "truncated"),
                    ("next", "termination_reason"), ("next", "step_count"), ("next", "diverged")):
            assert torch.equal(o[key].reshape(d[key].shape), d[key]), key
        for key in ("observation", ("next", "observation"), "action", "action_log_prob", ("next", "reward"),
                    ("next", "episode_reward")):
            torch.testing.assert_close(d[key], o[key].reshape(d[key].shape), atol=1e-5, rtol=0, msg=str(key))
        for name in d["next", "reward_terms"].keys():
            torch.testing.assert_close(d["next", "reward_terms", name], o["next", "reward_terms", name], atol=1e-5, rtol=0)
        for key, state in n.initial_state.items():
            torch.testing.assert_close(state, o[key][:, 0], atol=1e-5, rtol=0, msg=key)
    assert ended >= ROBOTS, "the test needs episodes that end and reset inside the batches"
    assert n.initial_state["actor_h"].abs().sum() > 0, "the second batch must resume carried states"


def test_the_critic_state_from_the_batch_is_the_stepped_critics(setup):
    """With train.collector.critic_in_collection=false the workers do not step the critic; the
    trainer computes its state at each batch's end from the batch (srbm.rl.grouped_update.
    final_states). That state equals the one a stepping worker carries into the next batch
    (1e-5 absolute), and a worker that does not step the critic collects the same steps."""
    from srbm.rl.grouped_update import final_states

    cfg, factory, models = setup
    stepped = _lean_batches(factory, models, seed=11, n=2)
    unstepped = _lean_batches(factory, models, seed=11, n=2, step_critic=False)
    states = final_states(models.critic_core, models.obs_norm, stepped[0])
    for key in models.critic_core.state_keys:
        torch.testing.assert_close(states[key], stepped[1].initial_state[key], atol=1e-5, rtol=0, msg=key)
        assert torch.count_nonzero(unstepped[1].initial_state[key]) == 0     # left to the trainer
    assert states["critic_h"].abs().sum() > 0, "some trajectory must cross into the second batch"
    assert stepped[0].data["is_init"][:, 1:].any(), "some episode must end inside the first batch"
    for a, b in zip(stepped, unstepped):
        for key in ("observation", "action", "action_log_prob", ("next", "reward"), "is_init"):
            assert torch.equal(a.data[key], b.data[key]), key


class RecordingOptimizer:
    """The trainer's optimizer interface: records each step's gradients, changes nothing."""

    def __init__(self, models) -> None:
        from srbm.rl.loss import make_optimizer

        self.inner = make_optimizer(models.actor, models.critic)
        self.grads: list[list[torch.Tensor]] = []

    def step(self) -> dict[str, float]:
        params = [p for group in self.inner.groups.values() for p in group]
        self.grads.append([p.grad.clone() if p.grad is not None else torch.zeros_like(p) for p in params])
        norms = {name: float(torch.nn.utils.get_total_norm([p.grad for p in ps if p.grad is not None]))
                 for name, ps in self.inner.groups.items()}
        for p in params:
            p.grad = None
        return norms


@pytest.mark.parametrize("parallel", [True, False])
def test_grouped_update_gives_the_torchrl_engines_losses_and_gradients(setup, parallel):
    from srbm.rl.batch import from_torchrl
    from srbm.rl.loss import make_loss
    from srbm.rl.ppo_update import ppo_update
    from srbm.rl.schema import SGDConfig

    cfg, factory, models = setup
    batch = _torchrl_batches(factory, models, seed=5, n=2)[1]     # carried states at its start
    rows, grads = {}, {}
    for engine in ("torchrl", "grouped"):
        m = copy.deepcopy(models)
        loss = make_loss(dict(cfg.train.loss), m.actor, m.critic)
        optim = RecordingOptimizer(m)
        sgd = dataclasses.replace(SGDConfig(), engine=engine, epochs=2, batch_size=8, group_size=3,
                                  parallel_networks=parallel)
        keys = [k for c in (m.actor_core, m.critic_core) for k in c.state_keys]
        torch.manual_seed(0)
        rows[engine] = ppo_update(m, loss, optim, from_torchrl(batch.clone(), keys), sgd)
        grads[engine] = optim.grads
    assert len(grads["grouped"]) == len(grads["torchrl"]) == rows["torchrl"]["adam_steps"] >= 4
    for old, new in zip(grads["torchrl"], grads["grouped"]):
        for g_old, g_new in zip(old, new):
            assert float((g_new - g_old).norm()) <= 1e-5 * float(g_old.norm()) + 1e-12
    for key in ("loss_critic", "explained_variance", "explained_variance_before", "advantage_std",
                "value_target_mean", "loss_critic_first_epoch", "grad_norm_actor", "grad_norm_critic"):
        assert rows["grouped"][key] == pytest.approx(rows["torchrl"][key], rel=1e-5), key
    # with the parameters left alone the ratio is 1: the surrogate is minus the mean normalised
    # advantage (0 up to rounding) and the KL 0, so these are compared absolutely
    for key in ("loss_objective", "loss_objective_last_epoch", "kl_approx", "clip_fraction"):
        assert rows["grouped"][key] == pytest.approx(rows["torchrl"][key], abs=1e-6), key
    assert rows["grouped"]["sgd_units"] == rows["torchrl"]["sgd_units"]
    assert rows["grouped"]["padding_fraction"] < rows["torchrl"]["padding_fraction"]
