"""Actor and critic networks from ``train.model`` (paper §V-A: an LSTM policy, two layers of 128).

Both networks read ``"observation"`` through one shared :class:`RunningNorm` (running mean and
variance over every observation collected so far; identity before the first update). A network
``kind`` is a builder in :data:`NETWORKS` whose keyword arguments are the fields of
:class:`srbm.rl.schema.NetworkConfig` (besides ``kind``):

* ``lstm``: ``LSTMModule(hidden_size, num_layers)`` then an MLP head (``cells`` hidden layers,
  none by default) to the outputs. Its hidden states live in the tensordict under
  ``"<name>_h"`` / ``"<name>_c"`` (``name`` = ``actor`` / ``critic``), primed to zeros at every
  reset by :func:`primers` (``TensorDictPrimer``s) and reset at ``"is_init"`` (``InitTracker``).
* ``mlp``: a feed-forward MLP with ``cells`` hidden layers.

Action parametrisation (``train.model.distribution``, :data:`DISTRIBUTIONS`): the actor's linear
output is the mean of a diagonal Gaussian over the 10 actions, with a state-independent std
(``std``; learned from there with ``learn_std: true``, else fixed). ``normal`` (default, as
osudrl/roadrunner: fixed std 0.13, no squashing): the action is the Gaussian sample, which the
environment clips to [-1, 1] before mapping it to PD set-points ``centre + action_scale * a (env.pd.centre)``;
the log-probability is the Gaussian's of the unclipped sample. ``tanh_normal``: the sample is
squashed by tanh into [-1, 1] (TorchRL's ``TanhNormal``; ``std`` is then the pre-tanh std).
The deterministic action (evaluation) is the mean (``normal``) or its tanh (``tanh_normal``). The critic
writes ``"state_value"``. A recurrent critic is stepped inside the collection policy
(:attr:`Models.collect_policy`) so that its hidden state is stored with the data: values
recomputed over sequences under ``set_recurrent_mode(True)`` then equal the step-by-step ones,
also for sequences that start mid-episode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import torch
from tensordict.nn import TensorDictModule, TensorDictModuleBase, TensorDictSequential
from torch import nn
from torchrl.modules import MLP, IndependentNormal, LSTMModule, ProbabilisticActor, TanhNormal
from torchrl.modules.utils import get_primers_from_module

from srbm.registry import Registry

OBS_KEY = "observation"
NORM_KEY = "observation_normalized"
ACTIVATIONS: dict[str, type[nn.Module]] = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU}

NETWORKS: Registry[Callable[..., tuple[TensorDictModuleBase, "NetworkCore"]]] = Registry("network kind")
# action distribution: (class, its keyword arguments)
DISTRIBUTIONS: Registry[tuple[type, dict]] = Registry("action distribution")
DISTRIBUTIONS.register("normal")((IndependentNormal, {}))
DISTRIBUTIONS.register("tanh_normal")((TanhNormal, {"low": -1.0, "high": 1.0}))


class RunningNorm(nn.Module):
    """``clip((x - mean) / sqrt(var + eps))`` with running statistics held in buffers (they are
    saved with the model and shipped to the collector workers with the weights). Each input has
    its own sample count, so that inputs added to a trained normaliser (:mod:`srbm.rl.widen`)
    start as a fresh one's; a checkpoint from before holds one count for all, read as that count
    for each."""

    FRESH = {"mean": 0.0, "var": 1.0, "count": 0.0}     # the statistics before any sample

    def __init__(self, size: int, clip: float = 10.0, eps: float = 1e-8, enabled: bool = True) -> None:
        super().__init__()
        self.clip = float(clip)
        self.eps = float(eps)
        self.enabled = bool(enabled)
        self.register_buffer("mean", torch.full((size,), self.FRESH["mean"]))
        self.register_buffer("var", torch.full((size,), self.FRESH["var"]))
        self.register_buffer("count", torch.full((size,), self.FRESH["count"], dtype=torch.float64))

    def _load_from_state_dict(self, state_dict, prefix, *args, **kwargs):
        count = state_dict.get(prefix + "count")
        if count is not None and count.dim() == 0:       # one count for all inputs (before per-input counts)
            state_dict[prefix + "count"] = count.expand(self.count.shape).clone()
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.enabled:
            return x
        return ((x - self.mean) / torch.sqrt(self.var + self.eps)).clamp(-self.clip, self.clip)

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Merge the statistics of a batch ``x`` (..., size) (Chan et al.'s parallel update)."""
        if not self.enabled:
            return
        x = x.reshape(-1, x.shape[-1]).to(torch.float64)
        n = x.shape[0]
        if n == 0:
            return
        mean_b, var_b = x.mean(0), x.var(0, unbiased=False)
        count = self.count                                # (size,), float64
        total = count + n
        delta = mean_b - self.mean.to(torch.float64)
        mean = self.mean.to(torch.float64) + delta * (n / total)
        m2 = self.var.to(torch.float64) * count + var_b * n + delta**2 * (count * n / total)
        self.mean.copy_(mean.to(self.mean.dtype))
        self.var.copy_((m2 / total).to(self.var.dtype))
        self.count.copy_(total)


class StateIndependentScale(nn.Module):
    """``loc -> (loc, scale)`` with ``scale = max(exp(log_std), min_std)``, one value per action,
    learned (a parameter) or fixed (a buffer; same state-dict key either way)."""

    def __init__(self, size: int, init_std: float, min_std: float, learn: bool = True) -> None:
        super().__init__()
        if not init_std > 0:
            raise ValueError(f"train.model.std must be > 0, not {init_std}")
        log_std = torch.full((size,), math.log(init_std))
        if learn:
            self.log_std = nn.Parameter(log_std)
        else:
            self.register_buffer("log_std", log_std)
        self.min_std = float(min_std)

    def forward(self, loc: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        scale = self.log_std.exp().clamp_min(self.min_std).expand_as(loc)
        return loc, scale


@dataclass
class NetworkCore:
    """The plain torch modules of one network (the same parameters as its TensorDict module):
    an optional ``nn.LSTM`` (batch first) and the head. The lean collector steps it and the
    grouped PPO update runs it over sequences, without tensordicts.

    Recurrent states are ``(h, c)`` of shape ``(num_layers, batch, hidden)``, ``nn.LSTM``'s own
    layout; the tensordicts of TorchRL's collectors hold them as ``(batch, num_layers, hidden)``
    under ``"<name>_h"`` / ``"<name>_c"``."""

    name: str
    lstm: nn.LSTM | None
    head: nn.Module

    @property
    def recurrent(self) -> bool:
        return self.lstm is not None

    @property
    def state_keys(self) -> tuple[str, ...]:
        return (f"{self.name}_h", f"{self.name}_c") if self.recurrent else ()

    def zero_state(self, batch: int) -> tuple[torch.Tensor, ...]:
        if not self.recurrent:
            return ()
        shape = (self.lstm.num_layers, int(batch), self.lstm.hidden_size)
        return torch.zeros(shape), torch.zeros(shape)

    def step(self, x: torch.Tensor, state: tuple[torch.Tensor, ...]) -> tuple[torch.Tensor, tuple]:
        """One step: ``x`` (N, in) -> output (N, out) and the next state."""
        if not self.recurrent:
            return self.head(x), ()
        y, (h, c) = self.lstm(x.unsqueeze(1), tuple(state))
        return self.head(y[:, 0]), (h, c)

    @property
    def input_weight(self) -> torch.Tensor:
        """The weight (out, in) that reads the (normalised) observation: the LSTM's first input
        weight, else the head's first linear layer's."""
        if self.recurrent:
            return self.lstm.weight_ih_l0
        return next(m for m in self.head.modules() if isinstance(m, nn.Linear)).weight

    def sequences(self, x: torch.Tensor, state: tuple[torch.Tensor, ...]) -> torch.Tensor:
        """``x`` (B, L, in) from the states ``state`` -> outputs (B, L, out)."""
        if not self.recurrent:
            return self.head(x)
        y, _ = self.lstm(x, tuple(state))
        return self.head(y)


@NETWORKS.register("lstm")
def lstm_network(in_features: int, out_features: int, name: str, *, hidden_size: int = 128,
                 num_layers: int = 2, cells: list[int] = (), activation: str = "tanh"
                 ) -> tuple[TensorDictModuleBase, NetworkCore]:
    """``NORM_KEY`` -> LSTM -> MLP head -> ``"<name>_out"``; recurrent."""
    lstm = LSTMModule(input_size=in_features, hidden_size=int(hidden_size), num_layers=int(num_layers),
                      in_keys=[NORM_KEY, f"{name}_h", f"{name}_c"],
                      out_keys=[f"{name}_features", ("next", f"{name}_h"), ("next", f"{name}_c")])
    head = MLP(in_features=int(hidden_size), out_features=out_features, num_cells=list(cells),
               activation_class=_activation(activation))
    if not lstm.lstm.batch_first:
        raise RuntimeError("torchrl's LSTMModule no longer builds a batch-first nn.LSTM: NetworkCore needs one")
    return TensorDictSequential(lstm, TensorDictModule(head, in_keys=[f"{name}_features"],
                                                       out_keys=[f"{name}_out"])), NetworkCore(name, lstm.lstm, head)


@NETWORKS.register("mlp")
def mlp_network(in_features: int, out_features: int, name: str, *, hidden_size: int = 128,
                num_layers: int = 2, cells: list[int] = (128, 128), activation: str = "tanh"
                ) -> tuple[TensorDictModuleBase, bool]:
    """``NORM_KEY`` -> MLP (``cells``) -> ``"<name>_out"``; feed-forward (``hidden_size`` and
    ``num_layers`` are the LSTM's and unused here)."""
    del hidden_size, num_layers
    net = MLP(in_features=in_features, out_features=out_features, num_cells=list(cells),
              activation_class=_activation(activation))
    return TensorDictModule(net, in_keys=[NORM_KEY], out_keys=[f"{name}_out"]), NetworkCore(name, None, net)


def _activation(name: str) -> type[nn.Module]:
    try:
        return ACTIVATIONS[str(name)]
    except KeyError:
        raise ValueError(f"unknown activation {name!r}; known: {', '.join(ACTIVATIONS)}") from None


def build_network(cfg, in_features: int, out_features: int, name: str) -> tuple[TensorDictModuleBase, NetworkCore]:
    """The network of ``cfg`` (a mapping: ``kind`` and that builder's keyword arguments)."""
    kwargs = {k: v for k, v in cfg.items() if k != "kind"}
    return NETWORKS.get(str(cfg["kind"]))(in_features, out_features, name, **kwargs)


@dataclass
class Models:
    actor: ProbabilisticActor            # observation -> action, action_log_prob (+ next hidden)
    critic: TensorDictModuleBase         # observation -> state_value (+ next hidden)
    obs_norm: RunningNorm                # shared by both
    collect_policy: TensorDictModuleBase  # what the collector runs: the actor (+ a recurrent critic)
    action_scale: StateIndependentScale  # the actor's std (learned or fixed)
    actor_core: NetworkCore              # the same parameters as plain modules (lean collector, grouped update)
    critic_core: NetworkCore
    distribution: tuple[type, dict]      # the action distribution's class and keyword arguments

    @property
    def actor_recurrent(self) -> bool:
        return self.actor_core.recurrent

    @property
    def critic_recurrent(self) -> bool:
        return self.critic_core.recurrent

    @property
    def recurrent(self) -> bool:
        return self.actor_recurrent or self.critic_recurrent

    def dist(self, actor_out: torch.Tensor):
        """The action distribution for the actor's raw output (..., actions)."""
        loc, scale = self.action_scale(actor_out)
        cls, kwargs = self.distribution
        return cls(loc, scale, **kwargs)

    def deterministic_action(self, dist) -> torch.Tensor:
        """The evaluation action of ``dist``: the mean (``normal``) or its tanh (``tanh_normal``),
        TorchRL's ``ExplorationType.DETERMINISTIC`` for these distributions."""
        return dist.deterministic_sample

    def state_dict(self) -> dict:
        return {"actor": self.actor.state_dict(), "critic": self.critic.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])


def make_models(model_cfg, obs_dim: int, action_spec) -> Models:
    """The actor, the critic and the collection policy of ``train.model`` (a mapping)."""
    cfg = model_cfg
    action_dim = int(action_spec.shape[-1])
    obs_norm = RunningNorm(obs_dim, clip=cfg.get("obs_norm_clip", 10.0), enabled=cfg.get("obs_norm", True))
    norm = TensorDictModule(obs_norm, in_keys=[OBS_KEY], out_keys=[NORM_KEY])

    actor_net, actor_core = build_network(cfg["actor"], obs_dim, action_dim, "actor")
    action_scale = StateIndependentScale(action_dim, cfg.get("std", 0.13), cfg.get("min_std", 1e-3),
                                         learn=bool(cfg.get("learn_std", False)))
    scale = TensorDictModule(action_scale, in_keys=["actor_out"], out_keys=["loc", "scale"])
    dist_class, dist_kwargs = DISTRIBUTIONS.get(str(cfg.get("distribution", "normal")))
    actor = ProbabilisticActor(
        TensorDictSequential(norm, actor_net, scale), in_keys=["loc", "scale"], spec=action_spec,
        distribution_class=dist_class, distribution_kwargs=dict(dist_kwargs), return_log_prob=True)

    critic_net, critic_core = build_network(cfg["critic"], obs_dim, 1, "critic")
    critic = TensorDictSequential(norm, critic_net,
                                  TensorDictModule(nn.Identity(), in_keys=["critic_out"], out_keys=["state_value"]))
    collect = TensorDictSequential(actor, critic) if critic_core.recurrent else actor
    return Models(actor=actor, critic=critic, obs_norm=obs_norm, collect_policy=collect,
                  action_scale=action_scale, actor_core=actor_core, critic_core=critic_core,
                  distribution=(dist_class, dict(dist_kwargs)))


def primers(models: Models):
    """``TensorDictPrimer``s of the hidden states of the recurrent networks (None if none)."""
    if not models.recurrent:
        return None
    return get_primers_from_module(models.collect_policy)
