"""Evaluation over randomized episodes (``train.eval.episodes`` per speed, ``task=eval``).

:func:`evaluate_episodes` runs ``episodes`` robots at once (one batched env) at a fixed
commanded speed, from the training start-state distribution (random reference phase, initial
noise) and under the ``randomization`` group, with the policy's deterministic action; every
robot's first episode counts, cut at ``steps`` policy steps (a *full* episode lasts that long).
Per speed it gives

* ``mean_episode_length``, ``survived_fraction`` (the fraction of full episodes) and
  ``episode_lengths``;
* ``speed_error``: mean over episodes of |mean v_x over the episode - v_cmd| (m/s);
* ``vx_error``: mean over episodes of the episode's mean |v_x - v_x^ref| (m/s), likewise
  ``orientation_error_deg`` (pelvis vs SRBM), ``foot_x_error`` / ``foot_y_error`` (feet
  relative to the CoM vs the reference's, m);
* ``termination_reasons``: episodes per reason (``time_limit``: full, or truncated by the env).
"""

from __future__ import annotations

import copy
from collections import Counter
from typing import Any

import numpy as np
import torch
from torchrl.envs import ExplorationType, set_exploration_type

from srbm import rotations as quat

ERROR_KEYS = ("vx_error", "orientation_error_deg", "foot_x_error", "foot_y_error")


def episode_env_configs(env_cfg, speed: float) -> dict[str, Any]:
    """A copy of the (plain) env config with the commanded speed fixed (all else as in training)."""
    env = copy.deepcopy(dict(env_cfg))
    env["command"] = dict(env.get("command") or {}, speed=float(speed))
    return env


def _step_errors(state) -> dict[str, np.ndarray]:
    ref = state.ref
    rel = state.foot_pos - state.com[:, None, :]
    rel_ref = ref["foot_pos"] - ref["p"][:, None, :]
    return {
        "vx": state.com_vel[:, 0],
        "vx_error": np.abs(state.com_vel[:, 0] - ref["v"][:, 0]),
        "orientation_error_deg": np.degrees(quat.angle(state.pelvis_quat, ref["q"])),
        "foot_x_error": np.abs(rel[..., 0] - rel_ref[..., 0]).mean(axis=1),
        "foot_y_error": np.abs(rel[..., 1] - rel_ref[..., 1]).mean(axis=1),
    }


def evaluate_episodes(models, env_factory, speed: float, episodes: int, steps: int, seed: int = 0) -> dict[str, Any]:
    """``episodes`` randomized episodes at ``speed`` (see the module docstring); ``env_factory``
    is a ``(num_envs=, seed=, seed_torch=) -> env`` over :func:`episode_env_configs`."""
    from srbm.env.rollout import run_first_episodes

    n = int(episodes)
    env = env_factory(num_envs=n, seed=seed, seed_torch=False)
    try:
        base = env.base_env
        full = min(int(steps), int(base.episode_steps))
        sums = {k: np.zeros(n) for k in ("vx", *ERROR_KEYS)}

        def accumulate(alive: np.ndarray) -> None:
            errors = _step_errors(base.last_state)
            for key in sums:
                sums[key] += np.where(alive, errors[key], 0.0)

        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            first = run_first_episodes(env, models.collect_policy, full, accumulate, base.termination_reasons)
    finally:
        env.close()
    lengths, reasons = first.lengths, first.reasons
    means = {k: v / np.maximum(lengths, 1) for k, v in sums.items()}
    out: dict[str, Any] = {
        "speed": float(speed),
        "episodes": n,
        "steps": full,
        "mean_episode_length": float(lengths.mean()),
        "survived_fraction": float(np.mean([r == "time_limit" for r in reasons])),
        "speed_error": float(np.abs(means["vx"] - float(speed)).mean()),
        "mean_forward_speed": float(means["vx"].mean()),
    }
    out.update({k: float(means[k].mean()) for k in ERROR_KEYS})
    out["termination_reasons"] = dict(Counter(reasons))
    out["episode_lengths"] = lengths.tolist()
    return out
