"""train.init_from onto a wider observation (srbm/rl/widen.py): the published policy widened onto
env/observation=paper_path gives exactly its old actions and values, whatever the new inputs;
its normaliser keeps the old blocks' statistics and starts the new ones fresh; any other change of
the observation is a one-line error naming the blocks."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from torchrl.data import Bounded

from conftest import REPO
from srbm.config import compose
from srbm.errors import ConfigError
from srbm.rl.models import make_models
from srbm.rl.resume import load_initial
from srbm.rl.widen import load_widened

POLICY = REPO / "policies" / "run_reference.pt"
CENTRE = "env.pd.centre=reference_feedforward"      # the published policy's action centre
SPEC = Bounded(low=-1.0, high=1.0, shape=(10,), dtype=torch.float32)


def _config(*overrides):
    return OmegaConf.to_container(compose(["task=train", CENTRE, *overrides]), resolve=True)


@pytest.fixture(scope="module")
def published():
    return torch.load(POLICY, weights_only=True)


def _widened(published, obs_dim=47, *overrides):
    _, state, widening = load_initial(POLICY, published["model_config"], obs_dim,
                                      _config("env/observation=paper_path", *overrides))
    models = make_models(published["model_config"], obs_dim, SPEC)
    load_widened(models, state["models"], widening)
    return models, widening


def test_the_widened_policy_gives_the_old_actions_and_values(published):
    """300 steps of 8 robots, LSTM states carried: observations drawn around the normaliser's
    statistics, the new blocks arbitrary (up to +-50, beyond the normaliser's clip): the actor's
    mean action and the critic's value equal the published policy's to 1e-6."""
    old = make_models(published["model_config"], 44, SPEC)
    old.load_state_dict(published["models"])
    new, widening = _widened(published)
    assert widening.added == ["path_lateral_offset", "path_heading_error"]
    columns = widening.columns()
    extra = torch.tensor([c for c in range(47) if c not in set(columns.tolist())])
    assert extra.tolist() == [44, 45, 46]
    gen = torch.Generator().manual_seed(0)
    mean, std = old.obs_norm.mean, old.obs_norm.var.sqrt()
    n, worst = 8, 0.0
    states = {key: (m.actor_core.zero_state(n), m.critic_core.zero_state(n)) for key, m in (("old", old), ("new", new))}
    with torch.no_grad():
        for step in range(300):
            x_old = mean + 1.5 * std * torch.randn(n, 44, generator=gen)
            x_new = torch.empty(n, 47)
            x_new[:, columns] = x_old
            x_new[:, extra] = 100.0 * (torch.rand(n, 3, generator=gen) - 0.5)
            outputs = {}
            for key, models, x in (("old", old, x_old), ("new", new, x_new)):
                actor_state, critic_state = states[key]
                z = models.obs_norm(x)
                action, actor_state = models.actor_core.step(z, actor_state)
                value, critic_state = models.critic_core.step(z, critic_state)
                states[key] = (actor_state, critic_state)
                outputs[key] = torch.cat([action, value], dim=1)
            worst = max(worst, float((outputs["old"] - outputs["new"]).abs().max()))
    print(f"largest difference over 300 steps x {n} robots: {worst:.3g}")
    assert worst < 1e-6
    with torch.no_grad():                    # the new inputs do reach the network: with a weight they count
        new.actor_core.input_weight[:, extra] = 1e-3
        z = new.obs_norm(x_new)
        moved = new.actor_core.step(z, states["new"][0])[0] - old.actor_core.step(old.obs_norm(x_old), states["old"][0])[0]
    assert moved.abs().max() > 1e-4
    # the normaliser: the old blocks' statistics as saved, the new blocks' a fresh normaliser's
    for key in ("mean", "var"):
        torch.testing.assert_close(getattr(new.obs_norm, key)[columns], getattr(old.obs_norm, key))
    assert new.obs_norm.mean[extra].eq(0).all() and new.obs_norm.var[extra].eq(1).all()
    count = float(published["models"]["actor"]["module.0.module.0.module.count"])
    assert new.obs_norm.count[columns].eq(count).all() and new.obs_norm.count[extra].eq(0).all()
    batch = torch.randn(500, 47, generator=gen) * 0.1 + 3.0
    new.obs_norm.update(batch)               # the first batch sets the new blocks, barely moves the old
    torch.testing.assert_close(new.obs_norm.mean[extra], batch[:, extra].mean(0))
    assert (new.obs_norm.mean[columns] - old.obs_norm.mean).abs().max() < 1e-3


def test_a_policy_onto_its_own_observation_loads_as_saved(published):
    _, state, widening = load_initial(POLICY, published["model_config"], 44, _config())
    assert widening.added == [] and widening.columns().tolist() == list(range(44))
    models = make_models(published["model_config"], 44, SPEC)
    load_widened(models, state["models"], widening)
    for net in ("actor", "critic"):
        for name, tensor in getattr(models, net).state_dict().items():
            torch.testing.assert_close(tensor, published["models"][net][name].expand_as(tensor).to(tensor.dtype))


@pytest.mark.parametrize("changes, message", [
    ({"left_foot_position": {"func": "motor_position"}}, "left_foot_position (width 3 in the checkpoint, 10 now)"),
    ({"clock": None}, "clock removed"),
    ({"right_foot_position": {"func": "foot_position", "params": {"foot": 0}}}, "right_foot_position declared otherwise"),
])
def test_any_other_change_of_the_observation_is_a_one_line_error(published, changes, message):
    from srbm.env.observations import declared_terms

    config = _config()
    terms = declared_terms("paper")
    for name, term in changes.items():
        if term is None:
            terms.pop(name)
        else:
            terms[name] = term
    config["env"]["observation"]["terms"] = terms
    size = {"left_foot_position": 51, "clock": 42}.get(next(iter(changes)), 44)
    with pytest.raises(ConfigError) as err:
        load_initial(POLICY, published["model_config"], size, config)
    text = str(err.value)
    assert message in text and "\n" not in text and text.startswith("train.init_from:")
