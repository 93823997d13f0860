"""What a collector hands the PPO update: one iteration's steps and the recurrent states they
started from.

``data`` is a ``[robots, T]`` tensordict (time last) with the keys every collector kind writes:
``observation``, ``is_init``, ``action``, ``action_log_prob`` and, under ``"next"``,
``observation``, ``reward``, ``done``, ``terminated``, ``truncated``, ``step_count`` (the episode's
length so far), ``episode_reward`` (its return so far), ``termination_reason``, ``diverged`` and
``reward_terms``. ``initial_state`` holds each recurrent network's state at the batch's first step,
``"<net>_h"`` / ``"<net>_c"`` of shape ``(robots, num_layers, hidden)`` (zeros where ``is_init``):
a trajectory that began in an earlier batch resumes from it, every other one starts from zeros.

TorchRL's collectors store a state at every step; :func:`from_torchrl` keeps their whole batch
in ``torchrl`` for the update engine that reads it (``train.sgd.engine=torchrl``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
from tensordict import TensorDict


@dataclass
class RolloutBatch:
    data: TensorDict
    initial_state: dict[str, torch.Tensor] = field(default_factory=dict)
    torchrl: TensorDict | None = None      # a TorchRL collector's full batch (every step's states)

    @property
    def shape(self) -> torch.Size:
        return self.data.shape

    def numel(self) -> int:
        return self.data.numel()


def from_torchrl(td: TensorDict, state_keys) -> RolloutBatch:
    """A TorchRL collector's ``[robots, T]`` batch: the states at its first step."""
    td = td.reshape(-1, td.shape[-1])
    return RolloutBatch(data=td, initial_state={key: td.get(key)[:, 0] for key in state_keys}, torchrl=td)
