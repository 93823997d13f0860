"""The PPO objective of ``train.loss`` and the optimizer of ``train.optim``.

A loss ``kind`` is a builder in :data:`LOSSES` taking ``(actor, critic)`` and the fields of
:class:`srbm.rl.schema.LossConfig`; it returns a :class:`Loss` (the loss module and its
advantage estimator).

``clip_ppo``: :class:`MaskedClipPPO` (the clipped surrogate of PPO, an L2/L1/smooth-L1 value
loss and an optional entropy bonus, every mean taken over the steps where ``"mask"`` is True:
padded steps of whole-trajectory minibatches contribute nothing, not even to the advantage
normalisation, the approximate KL, the clip fraction or the explained variance) with TorchRL's
``GAE(shifted=False, deactivate_vmap=True)``. With recurrent networks both must run under
``set_recurrent_mode(True)`` over ``[batch, time]`` tensordicts
(:func:`srbm.rl.ppo_update.recurrent`): log-probabilities and values then match the ones of the
collection steps; out of recurrent mode they are silently wrong. ``shifted=True`` and vmap both
break with an LSTM critic (NOTES.md).

Diagnostics per minibatch: ``kl_approx`` = mean((r - 1) - log r) (Schulman's k3 estimator of
KL(old || new), r the probability ratio), ``clip_fraction`` = fraction of steps with
|r - 1| > epsilon, ``explained_variance`` = 1 - Var(target - V) / Var(target).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import torch
import torch.nn.functional as F
from tensordict import TensorDict
from torch import nn
from torchrl.objectives.value import GAE

from srbm.registry import Registry

LOSSES: Registry[Callable[..., "Loss"]] = Registry("loss kind")


@dataclass
class Loss:
    module: Any          # td -> TensorDict of "loss_*" terms and diagnostics (MaskedClipPPO)
    advantage: Any       # td -> td with "advantage" and "value_target" (in place), values from its critic
    advantage_from_values: Any = None   # the same estimator reading "state_value" and ("next", "state_value")


VALUE_LOSSES: dict[str, Callable[[torch.Tensor, torch.Tensor], torch.Tensor]] = {
    "l2": lambda v, t: (v - t) ** 2,
    "l1": lambda v, t: (v - t).abs(),
    "smooth_l1": lambda v, t: F.smooth_l1_loss(v, t, reduction="none"),
}


def masked_mean(x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Mean of ``x`` over the True entries of ``mask`` (same shape); 0 where none are."""
    x = torch.where(mask, x, torch.zeros_like(x))
    return x.sum() / mask.sum().clamp_min(1)


class MaskedClipPPO(nn.Module):
    """Clipped-surrogate PPO over a ``[batch, time]`` tensordict with an optional ``"mask"``
    (True on real steps). Reads ``action``, ``action_log_prob``, ``advantage``, ``value_target``;
    returns ``loss_objective``, ``loss_critic`` (and ``loss_entropy`` with an entropy bonus) plus
    ``entropy``, ``kl_approx``, ``clip_fraction``, ``explained_variance``."""

    def __init__(self, actor, critic, *, clip_epsilon: float = 0.2, entropy_coeff: float = 0.0,
                 critic_coeff: float = 1.0, loss_critic_type: str = "l2", normalize_advantage: bool = True) -> None:
        super().__init__()
        if loss_critic_type not in VALUE_LOSSES:
            raise ValueError(f"train.loss.loss_critic_type must be one of {', '.join(VALUE_LOSSES)}, "
                             f"not {loss_critic_type!r}")
        self.actor_network = actor
        self.critic_network = critic
        self.clip_epsilon = float(clip_epsilon)
        self.entropy_coeff = float(entropy_coeff)
        self.critic_coeff = float(critic_coeff)
        self.value_loss = VALUE_LOSSES[loss_critic_type]
        self.normalize_advantage = bool(normalize_advantage)

    def entropy(self, dist) -> torch.Tensor:
        """The action distribution's entropy per step (a one-sample estimate for TanhNormal)."""
        try:
            return dist.entropy()
        except NotImplementedError:
            return -dist.log_prob(dist.rsample())

    def forward(self, td) -> TensorDict:
        adv = td.get("advantage")
        shape = adv.shape[:-1] if adv.shape[-1:] == (1,) else adv.shape
        mask = td.get("mask", None)
        mask = torch.ones(shape, dtype=torch.bool) if mask is None else mask.reshape(shape).bool()
        dist = self.actor_network.get_dist(td)
        log_prob = dist.log_prob(td.get("action")).reshape(shape)
        entropy = self.entropy(dist).reshape(shape)[mask] if self.entropy_coeff > 0 else None
        out = ppo_terms(self, log_prob[mask], td.get("action_log_prob").reshape(shape)[mask], adv.reshape(shape)[mask],
                        entropy)
        value = self.critic_network(td.clone(False)).get("state_value").reshape(shape)[mask]
        target = td.get("value_target").reshape(shape)[mask].detach()
        out["loss_critic"] = self.critic_coeff * self.value_loss(value, target).mean()
        with torch.no_grad():
            out["explained_variance"] = explained_variance(value, target)
        return TensorDict(out, batch_size=[])


def ppo_terms(loss: MaskedClipPPO, log_prob: torch.Tensor, old_log_prob: torch.Tensor, advantage: torch.Tensor,
              entropy: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
    """The actor's terms over the real steps of a minibatch (flat tensors): the clipped
    surrogate (advantages normalised over these steps when ``loss.normalize_advantage``), the
    entropy bonus, ``kl_approx`` and ``clip_fraction``."""
    adv = advantage
    if loss.normalize_advantage and adv.numel() > 1:
        mean = adv.mean()
        adv = (adv - mean) / (((adv - mean) ** 2).mean().sqrt() + 1e-8)
    log_ratio = log_prob - old_log_prob.detach()
    ratio = log_ratio.exp()
    eps = loss.clip_epsilon
    surrogate = torch.minimum(ratio * adv, ratio.clamp(1 - eps, 1 + eps) * adv)
    out = {"loss_objective": -surrogate.mean()}
    with torch.no_grad():
        out["kl_approx"] = ((ratio - 1) - log_ratio).mean()
        out["clip_fraction"] = ((ratio - 1).abs() > eps).float().mean()
    if entropy is not None:
        out["entropy"] = entropy.mean().detach()
        out["loss_entropy"] = -loss.entropy_coeff * entropy.mean()
    return out


def explained_variance(value: torch.Tensor, target: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
    """1 - Var(target - value) / Var(target) over the masked entries."""
    if mask is None:
        mask = torch.ones_like(target, dtype=torch.bool)

    def var(x):
        m = masked_mean(x, mask)
        return masked_mean((x - m) ** 2, mask)
    return 1.0 - var(target - value) / var(target).clamp_min(1e-12)


@LOSSES.register("clip_ppo")
def clip_ppo(actor, critic, *, gamma: float = 0.95, lmbda: float = 0.95, clip_epsilon: float = 0.2,
             entropy_coeff: float = 0.0, critic_coeff: float = 1.0, loss_critic_type: str = "l2",
             normalize_advantage: bool = True) -> Loss:
    advantage = GAE(gamma=float(gamma), lmbda=float(lmbda), value_network=critic, average_gae=False,
                    shifted=False, deactivate_vmap=True)
    from_values = GAE(gamma=float(gamma), lmbda=float(lmbda), value_network=None, average_gae=False,
                      shifted=False, deactivate_vmap=True)
    module = MaskedClipPPO(actor, critic, clip_epsilon=clip_epsilon, entropy_coeff=entropy_coeff,
                           critic_coeff=critic_coeff, loss_critic_type=loss_critic_type,
                           normalize_advantage=normalize_advantage)
    return Loss(module=module, advantage=advantage, advantage_from_values=from_values)


def make_loss(loss_cfg, actor, critic) -> Loss:
    """The loss of ``loss_cfg`` (a mapping: ``kind`` and that builder's keyword arguments)."""
    kwargs = {k: v for k, v in loss_cfg.items() if k != "kind"}
    return LOSSES.get(str(loss_cfg["kind"]))(actor, critic, **kwargs)


@dataclass
class Optimizer:
    adam: torch.optim.Adam
    groups: dict[str, list[torch.nn.Parameter]]     # "actor" / "critic" -> parameters
    max_grad_norm: float | None

    def step(self) -> dict[str, float]:
        """Clip each network's gradient norm, step, and return the norms before clipping."""
        norms = {}
        for name, params in self.groups.items():
            if self.max_grad_norm is not None:
                norms[name] = float(torch.nn.utils.clip_grad_norm_(params, self.max_grad_norm))
            else:
                norms[name] = float(torch.nn.utils.get_total_norm([p.grad for p in params if p.grad is not None]))
        self.adam.step()
        self.adam.zero_grad(set_to_none=True)
        return norms


def make_optimizer(actor, critic, *, actor_lr: float = 3e-4, critic_lr: float = 3e-4, eps: float = 1e-6,
                   max_grad_norm: float | None = 0.05) -> Optimizer:
    """One Adam with a parameter group per network (their own learning rates)."""
    actor_params = [p for p in actor.parameters() if p.requires_grad]
    ids = {id(p) for p in actor_params}
    critic_params = [p for p in critic.parameters() if p.requires_grad and id(p) not in ids]
    adam = torch.optim.Adam([{"params": actor_params, "lr": float(actor_lr), "name": "actor"},
                             {"params": critic_params, "lr": float(critic_lr), "name": "critic"}],
                            eps=float(eps))
    return Optimizer(adam=adam, groups={"actor": actor_params, "critic": critic_params},
                     max_grad_norm=None if max_grad_norm is None else float(max_grad_norm))
