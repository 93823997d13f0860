"""The epoch loop shared by the PPO update engines (:mod:`srbm.rl.ppo_update`): up to
``sgd.epochs`` passes, each over the minibatches an engine yields; per minibatch the engine's
``step`` computes the losses and their gradients, then one optimizer step; with
``sgd.target_kl`` the passes stop after an epoch whose mean approximate KL exceeds it. Returns
the iteration's optimisation metrics (means over minibatches, the first and last epoch's critic
and surrogate losses, Adam steps, epochs, the early stop)."""

from __future__ import annotations

from collections import defaultdict
from typing import Any, Callable, Iterable

import numpy as np
import torch

LOSS_KEYS = ("loss_objective", "loss_critic", "loss_entropy", "entropy", "kl_approx", "clip_fraction",
             "explained_variance")


def run_epochs(sgd, epoch: Callable[[], Iterable[Any]], step: Callable[[Any], Any], optim) -> dict[str, Any]:
    target_kl = None if sgd.target_kl is None else float(sgd.target_kl)
    sums: dict[str, list[float]] = defaultdict(list)
    first_epoch_critic: list[float] = []
    first_epoch_objective: list[float] = []
    epoch_objective: list[float] = []
    epochs_done, adam_steps, stopped = 0, 0, False
    for k in range(int(sgd.epochs)):
        epoch_kl: list[float] = []
        epoch_objective = []
        for minibatch in epoch():
            out = step(minibatch)
            norms = optim.step()
            adam_steps += 1
            for key in LOSS_KEYS:
                if key in out.keys():
                    sums[key].append(float(out[key].detach().mean()))
            for name, value in norms.items():
                sums[f"grad_norm_{name}"].append(value)
            epoch_kl.append(float(out["kl_approx"]))
            epoch_objective.append(float(out["loss_objective"].detach()))
            if k == 0:
                first_epoch_critic.append(float(out["loss_critic"].detach()))
                first_epoch_objective.append(epoch_objective[-1])
        epochs_done += 1
        if target_kl is not None and float(np.mean(epoch_kl)) > target_kl:
            stopped = True
            break
    row: dict[str, Any] = {k: float(np.mean(v)) for k, v in sums.items()}
    # the critic's fit within this iteration: first epoch vs last epoch (all minibatches)
    row["loss_critic_first_epoch"] = float(np.mean(first_epoch_critic))
    row["loss_critic_last_epoch"] = float(np.mean(sums["loss_critic"][-len(first_epoch_critic):]))
    # the surrogate on the first epoch's minibatches and on the last's (data earlier epochs trained on)
    row["loss_objective_first_epoch"] = float(np.mean(first_epoch_objective))
    row["loss_objective_last_epoch"] = float(np.mean(epoch_objective))
    row["minibatches"] = adam_steps
    row["adam_steps"] = adam_steps
    row["epochs"] = epochs_done
    row["kl_early_stop"] = int(stopped)
    return row


def batch_metrics(models, data) -> dict[str, float]:
    """After the passes: the batch's advantage spread and value targets, the policy's std; and
    the observation normaliser takes in the batch (so every update sees the statistics its
    data were collected with)."""
    with torch.no_grad():
        models.obs_norm.update(data["observation"])
    return {"advantage_std": float(data["advantage"].std()),
            "value_target_mean": float(data["value_target"].mean()),
            "action_std": float(models.action_scale.log_std.detach().exp().mean())}
