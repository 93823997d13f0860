"""The one episode loop, and the policies of ``task=rollout``.

:func:`run_episode` steps an environment (a :class:`~srbm.env.locomotion_env.LocomotionEnv`, bare or
wrapped in TorchRL transforms) from a reset until its episode ends or ``max_steps`` steps, with
``policy`` choosing the actions, and keeps what ``observe(td, action)`` takes of the state after
the reset (``action`` None) and after every step; :func:`run_first_episodes` runs every robot
of a batched environment through its first episode (``task=eval``'s statistics,
``srbm.bench.zero_action``). It serves ``task=rollout``
(:func:`rollout_episode`) and the evaluation rollouts of :mod:`srbm.rl.evaluate`.

:func:`rollout_episode` runs one episode with a :data:`POLICIES` entry (``zero``, ``random``;
more register themselves) and returns its summary (steps taken, termination reason, return, each
reward term's sum (contributions add up to the return) and mean raw value, policy steps per
second (environment stepping and policy only), speed, seed) with the per-step frames that
:mod:`srbm.viz.rollout_recordings` draws. Writing them is ``srbm.tasks.rollout``'s job.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import torch
from torchrl.envs.utils import step_mdp

from srbm.registry import Registry

Policy = Callable[[Any], Any]
POLICIES: Registry[Callable[..., Policy]] = Registry("rollout policy")


@POLICIES.register("zero")
def zero_policy(env, seed: int = 0) -> Policy:
    """Hold the action centre (:mod:`srbm.env.actions`)."""
    def policy(td):
        td.set("action", torch.zeros(env.action_spec.shape, device=env.device))
        return td
    return policy


@POLICIES.register("random")
def random_policy(env, seed: int = 0) -> Policy:
    """Uniform actions in [-1, 1], seeded from ``seed``."""
    gen = torch.Generator().manual_seed(int(seed or 0))

    def policy(td):
        action = torch.rand(env.action_spec.shape, generator=gen) * 2 - 1
        td.set("action", action.to(env.device))
        return td
    return policy


@dataclass
class Episode:
    """What :func:`run_episode` kept: a frame after the reset and one per step."""

    frames: list[Any]
    steps: int              # steps taken
    reason: int             # the last step's termination_reason code (0: none, i.e. not terminated)
    terminated: bool
    stepping_s: float       # time in the policy and env.step (not in observe)


def run_episode(env, policy: Policy, max_steps: int, observe: Callable[[Any, Any], Any]) -> Episode:
    """One episode of robot 0 (see the module docstring)."""
    td = env.reset()
    frames = [observe(td, None)]
    steps, reason, terminated, stepping = 0, 0, False, 0.0
    for _ in range(int(max_steps)):
        start = time.perf_counter()
        td = env.step(policy(td))
        stepping += time.perf_counter() - start
        nxt = td.get("next")
        steps += 1
        frames.append(observe(nxt, td.get("action")))
        if bool(nxt.get("done").reshape(-1)[0]):
            reason = int(nxt.get("termination_reason").reshape(-1)[0])
            terminated = bool(nxt.get("terminated").reshape(-1)[0])
            break
        td = step_mdp(td)
    return Episode(frames=frames, steps=steps, reason=reason, terminated=terminated, stepping_s=stepping)


@dataclass
class FirstEpisodes:
    """What :func:`run_first_episodes` measured of every robot's first episode."""

    lengths: np.ndarray     # (N,) steps of each robot's first episode
    reasons: list[str]      # its termination reason, "time_limit" if it was not terminated


def run_first_episodes(env, policy: Policy, steps: int, on_step: Callable[[np.ndarray], None] | None = None,
                       reasons: tuple[str, ...] | None = None) -> FirstEpisodes:
    """Every robot's first episode from one reset of the batched ``env`` (bare or wrapped), cut
    at ``steps`` policy steps. ``on_step(alive)`` runs after each step with the (N,) mask of the
    robots whose first episode that step belongs to; ``reasons`` names the termination codes
    (default ``env.termination_reasons``)."""
    names = env.termination_reasons if reasons is None else reasons
    n = int(env.batch_size[0])
    lengths = np.zeros(n, dtype=int)
    alive = np.ones(n, dtype=bool)
    ended = ["time_limit"] * n
    td = env.reset()
    for _ in range(int(steps)):
        td = env.step(policy(td))
        if on_step is not None:
            on_step(alive)
        lengths += alive
        nxt = td["next"]
        done = nxt["done"].reshape(n).numpy()
        terminated = nxt["terminated"].reshape(n).numpy()
        codes = nxt["termination_reason"].reshape(n).numpy()
        for i in np.flatnonzero(alive & done & terminated):
            ended[i] = names[int(codes[i])]
        alive &= ~done
        if not alive.any():
            break
        td = step_mdp(td)
    return FirstEpisodes(lengths=lengths, reasons=ended)


def _frame(env, td, action) -> dict[str, Any]:
    """What the recording shows of robot 0 after a reset or a step."""
    data = env.sim.datas[0]
    state = env.last_state
    names = env.rewards.names
    terms = td.get("reward_terms")
    values = {}
    if action is not None:
        raw = env.last_reward_values
        values = {n: float(raw[n][0]) for n in names}
    return {
        "time": float(env.episode_time[0]),
        "xpos": data.xpos.copy(), "xquat": data.xquat.copy(), "qpos": data.qpos.copy(),
        "foot_force": state.foot_force[0].copy(),
        "com": state.com[0].copy(), "foot_pos": state.foot_pos[0].copy(),
        "ref_p": state.ref["p"][0].copy(), "ref_feet": state.ref["foot_pos"][0].copy(),
        "ref_contact": state.ref["contact"][0].copy(),
        "terms": {n: float(terms.get(n).item()) for n in names},
        "values": values,
        "reward": float(td.get("reward").item()) if "reward" in td.keys() else 0.0,
    }


def rollout_episode(env, policy_name: str = "zero", seed: int = 0) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """One episode of the one-robot ``env`` under the policy ``policy_name``: ``(summary, frames)``."""
    policy = POLICIES.get(str(policy_name))(env, seed=int(seed))
    episode = run_episode(env, policy, env.episode_steps, lambda td, action: _frame(env, td, action))
    frames, steps = episode.frames, episode.steps
    reason = env.termination_reasons[episode.reason] if episode.terminated else "time_limit"
    names = list(env.rewards.names)
    summary = {
        "steps": steps,
        "termination_reason": reason,
        "diverged": reason == "diverged",
        "return": float(sum(f["reward"] for f in frames[1:])),
        "reward_terms": {n: float(sum(f["terms"][n] for f in frames[1:])) for n in names},
        "reward_term_means": {n: float(np.mean([f["values"][n] for f in frames[1:]])) if steps else 0.0
                              for n in names},
        "policy_steps_per_second": steps / episode.stepping_s if episode.stepping_s > 0 else 0.0,
        "speed": float(env.commanded_speed[0]),
        "policy": str(policy_name),
        "seed": int(seed),
        "reference_period": float(env.references()[0].period),
        "episode_time": float(frames[-1]["time"]),
    }
    return summary, frames
