"""The PPO update over whole trajectories without the padding (``train.sgd.engine=grouped``).

The same algorithm as the ``torchrl`` engine (:mod:`srbm.rl.ppo_update`): GAE over the batch,
then ``epochs`` passes over shuffled minibatches of ``batch_size`` whole trajectories, each
network started from its trajectory's stored recurrent state, a masked clipped-PPO step per
minibatch. Two things make it cheaper:

* **Length groups.** A minibatch's trajectories are sorted by length and cut into groups of
  ``sgd.group_size``; each group is padded only to its own longest trajectory and run through
  ``nn.LSTM`` as one batch. A recurrent network's output for a sequence does not depend on the
  other sequences of its batch, and the losses are means over the real steps of the whole
  minibatch, so the minibatch's loss is the padded one's up to rounding, at a fraction of the
  padded steps (CPU LSTMs cost the same per sequence step at batch 16 as at 64).
* **The networks in parallel.** The actor's terms (surrogate, entropy) and the critic's value loss
  share no parameters: with ``sgd.parallel_networks`` each minibatch's critic pass and backward run
  on a second thread while the actor's run on this one (torch releases the GIL in its kernels),
  then one Adam step takes both gradients.

GAE: the critic runs once over every trajectory extended by its last ``next`` observation, which
gives each step's value and its successor's (inside a trajectory the next observation is the
following step's observation; at the trajectory's end it is the terminal or the batch's last
observation); TorchRL's ``GAE`` then computes the advantages from those values. The shuffle
draws one ``torch.randperm`` per epoch, as the ``torchrl`` engine does, so both engines see the
same minibatches from the same RNG state (``tests/test_update_engines.py``).
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict

from srbm.rl.batch import RolloutBatch
from srbm.rl.loss import explained_variance, ppo_terms
from srbm.rl.minibatch import trajectory_spans
from srbm.rl.update_epochs import batch_metrics, run_epochs


@dataclass
class Group:
    """Trajectories of similar length, padded to the longest: gather indices and the mask."""

    rows: torch.Tensor       # (B,)
    lengths: torch.Tensor    # (B,)
    times: torch.Tensor      # (B, L) each trajectory's steps, clamped to its last one
    mask: torch.Tensor       # (B, L) real steps
    states: dict[str, tuple[torch.Tensor, torch.Tensor]]   # network -> (h, c) (layers, B, H)


class Trajectories:
    """The batch's trajectories (row, start, length), their initial states and the grouping."""

    def __init__(self, batch: RolloutBatch, cores, group_size: int) -> None:
        data = batch.data
        is_init = data.get("is_init")
        rows, starts, lengths = trajectory_spans(is_init)
        self.rows = torch.as_tensor(rows, dtype=torch.long)
        self.starts = torch.as_tensor(starts, dtype=torch.long)
        self.lengths = torch.as_tensor(lengths, dtype=torch.long)
        self.count = len(rows)
        self.group_size = max(int(group_size), 1)
        # a trajectory resumes the batch's initial state only where it began in an earlier batch
        carried = (self.starts == 0) & ~is_init.reshape(is_init.shape[0], -1)[self.rows, 0].bool()
        self.initial: dict[str, tuple[torch.Tensor, torch.Tensor]] = {}
        for core in cores:
            if not core.recurrent:
                continue
            pair = []
            for key in core.state_keys:
                state = batch.initial_state[key][self.rows]            # (count, layers, H)
                pair.append(torch.where(carried[:, None, None], state, torch.zeros_like(state)))
            self.initial[core.name] = (pair[0], pair[1])

    def groups(self, idx: torch.Tensor, extra: int = 0) -> list[Group]:
        """``idx`` (trajectory indices) sorted by length and cut into groups of ``group_size``,
        each ``extra`` steps wider than its longest trajectory."""
        order = torch.argsort(self.lengths[idx], descending=True, stable=True)
        idx = idx[order]
        out = []
        for g in range(0, len(idx), self.group_size):
            gi = idx[g:g + self.group_size]
            n = self.lengths[gi]
            offset = torch.arange(int(n.max()) + int(extra))
            mask = offset[None, :] < n[:, None]
            times = self.starts[gi][:, None] + torch.minimum(offset[None, :], n[:, None] - 1)
            states = {name: (h[gi].transpose(0, 1).contiguous(), c[gi].transpose(0, 1).contiguous())
                      for name, (h, c) in self.initial.items()}
            out.append(Group(rows=self.rows[gi], lengths=n, times=times, mask=mask, states=states))
        return out

    def padding_fraction(self, batch_size: int) -> float:
        """Padded steps / all steps of the grouped minibatches of one random split (metrics)."""
        perm = torch.as_tensor(np.random.default_rng(0).permutation(self.count))
        real = padded = 0
        for idx in perm.split(int(batch_size)):
            for group in self.groups(idx):
                real += int(group.mask.sum())
                padded += group.mask.numel()
        return 1.0 - real / max(padded, 1)


def _run(core, norm, obs: torch.Tensor, group: Group) -> torch.Tensor:
    """A network's outputs over one group (B, L, out)."""
    x = norm(obs[group.rows[:, None], group.times])
    return core.sequences(x, group.states.get(core.name, ()))


@torch.no_grad()
def values_and_next(models, data: TensorDict, traj: Trajectories) -> tuple[torch.Tensor, torch.Tensor]:
    """Each step's value and the value of its next observation, (robots, T, 1) both: the critic
    over each trajectory followed by the next observation of its last step."""
    obs = data.get("observation")
    next_obs = data.get(("next", "observation"))
    robots, steps = obs.shape[:2]
    value = torch.zeros(robots, steps, 1)
    nxt = torch.zeros(robots, steps, 1)
    for group in traj.groups(torch.arange(traj.count), extra=1):
        b = torch.arange(len(group.rows))
        x = obs[group.rows[:, None], group.times].clone()
        x[b, group.lengths] = next_obs[group.rows, group.times[b, group.lengths - 1]]
        v = models.critic_core.sequences(models.obs_norm(x), group.states.get("critic", ()))[..., 0]
        rows = group.rows[:, None].expand_as(group.times)[group.mask]
        times = group.times[group.mask]
        value[rows, times, 0] = v[group.mask]
        nxt[rows, times, 0] = v[:, 1:][group.mask[:, :-1]]
    return value, nxt


@torch.no_grad()
def final_states(core, norm, batch: RolloutBatch) -> dict[str, torch.Tensor]:
    """``core``'s recurrent state after each robot's last step of ``batch`` (``"<net>_h"`` /
    ``"<net>_c"``, (robots, layers, hidden)): the state a collector stepping ``core`` would carry
    into the next batch. Each robot's last trajectory is run from its initial state (the batch's,
    where it began in an earlier batch; zeros otherwise) as one packed sequence; zeros where the
    robot's episode ended at the last step (the next batch starts it afresh)."""
    data = batch.data
    is_init = data.get("is_init")
    robots, steps = is_init.shape[:2]
    rows, starts, lengths = trajectory_spans(is_init)
    last = np.flatnonzero(starts + lengths == steps)          # one per robot, row-major
    rows, starts, lengths = (torch.as_tensor(a[last], dtype=torch.long) for a in (rows, starts, lengths))
    carried = (starts == 0) & ~is_init.reshape(robots, steps)[rows, 0].bool()
    h0, c0 = (torch.where(carried[:, None, None], batch.initial_state[key][rows], 0.0).transpose(0, 1).contiguous()
              for key in core.state_keys)
    offset = torch.arange(int(lengths.max()))
    times = starts[:, None] + torch.minimum(offset[None, :], lengths[:, None] - 1)
    x = norm(data.get("observation")[rows[:, None], times])
    packed = torch.nn.utils.rnn.pack_padded_sequence(x, lengths, batch_first=True, enforce_sorted=False)
    _, (h, c) = core.lstm(packed, (h0, c0))
    ended = data.get(("next", "done")).reshape(robots, steps)[rows, -1].bool()
    out = {}
    for key, state in zip(core.state_keys, (h, c)):
        state = torch.where(ended[None, :, None], 0.0, state).transpose(0, 1)
        full = torch.zeros(robots, *state.shape[1:])
        full[rows] = state
        out[key] = full
    return out


class _Pass:
    """The actor's and the critic's halves of one minibatch step."""

    def __init__(self, models, data: TensorDict, loss_module) -> None:
        self.models = models
        self.obs = data.get("observation")
        self.action = data.get("action")
        self.old_log_prob = data.get("action_log_prob")
        self.advantage = data.get("advantage")
        self.target = data.get("value_target")
        self.loss = loss_module

    def _flat(self, tensor: torch.Tensor, groups: list[Group]) -> torch.Tensor:
        return torch.cat([tensor[g.rows[:, None], g.times][g.mask] for g in groups])

    def actor(self, groups: list[Group]) -> dict[str, torch.Tensor]:
        m = self.models
        log_probs, entropies = [], []
        for g in groups:
            dist = m.dist(_run(m.actor_core, m.obs_norm, self.obs, g))
            log_probs.append(dist.log_prob(self.action[g.rows[:, None], g.times])[g.mask])
            if self.loss.entropy_coeff > 0:
                entropies.append(self.loss.entropy(dist)[g.mask])
        terms = ppo_terms(self.loss, torch.cat(log_probs),
                          self._flat(self.old_log_prob, groups),
                          self._flat(self.advantage, groups).reshape(-1),
                          torch.cat(entropies) if entropies else None)
        total = terms["loss_objective"] + terms.get("loss_entropy", 0.0)
        total.backward()
        return terms

    def critic(self, groups: list[Group]) -> dict[str, torch.Tensor]:
        m = self.models
        values = torch.cat([_run(m.critic_core, m.obs_norm, self.obs, g)[..., 0][g.mask] for g in groups])
        target = self._flat(self.target, groups).reshape(-1)
        loss = self.loss.critic_coeff * self.loss.value_loss(values, target).mean()
        loss.backward()
        with torch.no_grad():
            ev = explained_variance(values.detach(), target)
        return {"loss_critic": loss, "explained_variance": ev}


def grouped_update(models, loss, optim, batch: RolloutBatch, sgd) -> dict[str, Any]:
    """GAE, then the minibatch passes (see the module docstring); the iteration's metrics."""
    data = batch.data.select("observation", "action", "action_log_prob", "is_init",
                             ("next", "observation"), ("next", "reward"), ("next", "done"),
                             ("next", "terminated"), ("next", "truncated"))
    traj = Trajectories(batch, (models.actor_core, models.critic_core), int(sgd.group_size))
    start = time.perf_counter()
    value, next_value = values_and_next(models, data, traj)
    data.set("state_value", value)
    data.set(("next", "state_value"), next_value)
    with torch.no_grad():
        loss.advantage_from_values(data)
    gae_s = time.perf_counter() - start
    row: dict[str, Any] = {"explained_variance_before": float(explained_variance(
        value.reshape(-1), data["value_target"].reshape(-1)))}
    step = _Pass(models, data, loss.module)
    pool = ThreadPoolExecutor(1) if bool(sgd.parallel_networks) else None

    def epoch():
        return torch.randperm(traj.count).split(int(sgd.batch_size))

    def minibatch_step(idx):
        groups = traj.groups(idx)
        if pool is None:
            out = step.actor(groups)
            out.update(step.critic(groups))
            return out
        critic = pool.submit(step.critic, groups)
        out = step.actor(groups)
        out.update(critic.result())
        return out

    try:
        row.update(run_epochs(sgd, epoch, minibatch_step, optim))
    finally:
        if pool is not None:
            pool.shutdown()
    row.update(batch_metrics(models, data))
    row["sgd_units"] = traj.count
    row["padding_fraction"] = traj.padding_fraction(int(sgd.batch_size))
    row["gae_s"] = gae_s
    return row
