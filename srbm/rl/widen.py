"""A trained policy onto a wider observation (``train.init_from`` with added observation blocks).

A checkpoint's observation blocks (``env.observation.terms``: name -> declaration, their widths
from the robot, :mod:`srbm.env.observations`) may be a subset of the new environment's, matched
by name, declaration and width, in any order. :func:`observation_widening` says where each old
block sits now and which blocks are new; any other difference (a block removed, declared
otherwise or of another width) is a one-line :class:`ConfigError` that names the blocks.

:func:`load_widened` loads the checkpoint's networks into networks of the new observation size:
every tensor as saved, except those that read the observation:

* the first layer's weight (:attr:`srbm.rl.models.NetworkCore.input_weight`, actor and critic):
  the old blocks' columns copied, the new blocks' zero;
* the observation normaliser's mean, variance and per-input count: the old blocks' copied, the
  new blocks' as a fresh normaliser's (:attr:`RunningNorm.FRESH`: their first batch sets them).

So at step 0 the widened actor and critic give exactly the old outputs, whatever the new inputs
are (their normalised values, clipped and finite, meet zero weights), and fine-tuning teaches the
new columns from there.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from srbm.errors import ConfigError, FileProblem
from srbm.rl.models import Models, RunningNorm

Layout = tuple[tuple[str, int], ...]   # (block name, width) in order


@dataclass(frozen=True)
class Widening:
    old: Layout      # the checkpoint's blocks, in its order
    new: Layout      # this environment's

    @property
    def added(self) -> list[str]:
        """The new blocks (in the new order)."""
        old = dict(self.old)
        return [name for name, _ in self.new if name not in old]

    def columns(self) -> torch.Tensor:
        """(old size,) int64: the new observation's column of each of the old one's."""
        starts, start = {}, 0
        for name, width in self.new:
            starts[name], start = start, start + width
        return torch.tensor([starts[name] + k for name, width in self.old for k in range(width)], dtype=torch.int64)

    @property
    def size(self) -> int:
        return sum(width for _, width in self.new)


def _blocks(env: dict[str, Any], whose: str) -> tuple[dict[str, Any], Layout]:
    """``(terms, layout)`` of a plain env config whose declared defaults are written out
    (:func:`srbm.rl.resume.with_declared_defaults`); a term that cannot be built is a one-line
    error naming ``whose`` observation it is."""
    from srbm.env.observations import ObservationManager
    from srbm.robot_model import env_robot_model

    terms = env["observation"]["terms"]
    try:
        return terms, ObservationManager(terms, env_robot_model(env.get("robot"), env.get("name"))).layout
    except (KeyError, TypeError, ValueError) as exc:
        message = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
        raise ConfigError(f"train.init_from: {whose} observation: {message}") from None


def observation_widening(saved_env: dict[str, Any], env: dict[str, Any]) -> Widening:
    """Where the blocks of ``saved_env`` (the checkpoint's env config) sit in ``env``'s
    observation; a ConfigError naming every block that does not fit."""
    saved_terms, old = _blocks(saved_env, "the checkpoint's")
    terms, new = _blocks(env, "this environment's")
    widths = dict(new)
    problems = []
    for name, width in old:
        if name not in widths:
            problems.append(f"{name} removed")
        elif widths[name] != width:
            problems.append(f"{name} (width {width} in the checkpoint, {widths[name]} now)")
        elif saved_terms[name] != terms[name]:
            problems.append(f"{name} declared otherwise ({saved_terms[name]}, now {terms[name]})")
    if problems:
        raise ConfigError("train.init_from: the checkpoint's observation blocks must all be in this environment's, "
                          f"as they were (only blocks may be added): {'; '.join(problems)}")
    return Widening(old=tuple(old), new=tuple(new))


def load_widened(models: Models, state: dict[str, Any], widening: Widening, source: str = "the checkpoint") -> None:
    """``state`` (:meth:`Models.state_dict` of a checkpoint of ``widening.old``'s observation)
    into ``models`` (built for ``widening.new``'s), as the module docstring says."""
    columns = widening.columns()
    norm = models.obs_norm
    fill = {id(getattr(norm, key)): value for key, value in RunningNorm.FRESH.items()}
    fill.update({id(core.input_weight): 0.0 for core in (models.actor_core, models.critic_core)})
    widened = {}
    for net in ("actor", "critic"):
        saved, target = state[net], getattr(models, net).state_dict(keep_vars=True)
        if set(saved) != set(target):
            raise FileProblem(f"{source}: its {net} holds other tensors than this network's "
                              f"({', '.join(sorted(set(saved) ^ set(target)))})")
        out = {}
        for name, tensor in target.items():
            if id(tensor) in fill:
                value = torch.full_like(tensor.detach(), fill[id(tensor)])
                value[..., columns] = saved[name].to(value.dtype)
                out[name] = value
            else:
                out[name] = saved[name]
        widened[net] = out
    models.load_state_dict(widened)
