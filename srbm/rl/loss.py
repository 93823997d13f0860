"""The PPO objective of ``train.loss`` and the optimizer of ``train.optim``.

A loss ``kind`` is a builder in :data:`LOSSES` taking ``(actor, critic)`` and the fields of
:class:`srbm.rl.schema.LossConfig`; it returns a :class:`Loss` (the loss module and its
advantage estimator).

``clip_ppo``: TorchRL ``ClipPPOLoss`` with ``GAE(shifted=False, deactivate_vmap=True)``. With
recurrent networks both must run under ``set_recurrent_mode(True)`` over ``[batch, time]``
tensordicts (:func:`srbm.rl.trainer.recurrent`): log-probabilities and values then match the
ones of the collection steps; out of recurrent mode they are silently wrong. ``shifted=True``
and vmap both break with an LSTM critic (NOTES.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import torch
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from srbm.registry import Registry

LOSSES: Registry[Callable[..., "Loss"]] = Registry("loss kind")


@dataclass
class Loss:
    module: Any          # a torchrl LossModule: td -> TensorDict of "loss_*" terms and diagnostics
    advantage: Any       # td -> td with "advantage" and "value_target" (in place)


@LOSSES.register("clip_ppo")
def clip_ppo(actor, critic, *, gamma: float = 0.95, lmbda: float = 0.95, clip_epsilon: float = 0.2,
             entropy_coeff: float = 0.0, critic_coeff: float = 1.0, loss_critic_type: str = "l2",
             normalize_advantage: bool = True) -> Loss:
    advantage = GAE(gamma=float(gamma), lmbda=float(lmbda), value_network=critic, average_gae=False,
                    shifted=False, deactivate_vmap=True)
    module = ClipPPOLoss(actor_network=actor, critic_network=critic, clip_epsilon=float(clip_epsilon),
                         entropy_bonus=float(entropy_coeff) > 0, entropy_coeff=float(entropy_coeff),
                         critic_coeff=float(critic_coeff), loss_critic_type=str(loss_critic_type),
                         normalize_advantage=bool(normalize_advantage))
    return Loss(module=module, advantage=advantage)


def make_loss(loss_cfg, actor, critic) -> Loss:
    from srbm.rl.models import _plain

    cfg = _plain(loss_cfg)
    kwargs = {k: v for k, v in cfg.items() if k != "kind"}
    return LOSSES.get(str(cfg["kind"]))(actor, critic, **kwargs)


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
