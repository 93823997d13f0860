"""``task=rollout`` (``python -m srbm task=rollout policy=zero speed=2.0``): one recorded episode.

A one-robot environment from ``env``, ``reward``, ``randomization`` and ``termination`` (model
from ``robot.mjcf``), the commanded speed fixed to ``speed`` (drawn from the library's range
with ``seed`` when null), one episode under the policy ``policy`` (:data:`srbm.env.rollout.POLICIES`:
``zero``, ``random``). Writes to the job's directory

* ``recording.rrd``: the simulated Cassie beside its SRBM reference and each reward term's
  contribution per step (:mod:`srbm.viz.rollout_recordings`);
* ``summary.json`` (atomically): :func:`srbm.env.rollout.rollout_episode`'s summary.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from srbm.errors import ConfigError
from srbm.io import atomic_write_json
from srbm.rl.inputs import RLRun
from srbm.tasks import TASKS
from srbm.tasks.rl_config import rl_provider, rl_run


def record_rollout(run: RLRun, provider, out_dir: Path, policy: str = "zero",
                   speed: float | None = None) -> dict[str, Any]:
    """Run, record and summarise one episode into ``out_dir`` (see the module docstring)."""
    from srbm.env import make_env
    from srbm.env.rollout import rollout_episode
    from srbm.viz.rollout_recordings import record_episode

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if speed is None:
        lo, hi = provider.speed_range
        speed = float(np.random.default_rng(run.seed).uniform(lo, hi))
    env_cfg = copy.deepcopy(run.env)
    env_cfg["command"] = dict(env_cfg.get("command") or {}, speed=float(speed))
    env = make_env(env_cfg, run.reward, run.randomization, provider, mjcf=run.mjcf, num_envs=1, seed=run.seed,
                   termination_cfg=run.termination)
    try:
        summary, frames = rollout_episode(env, policy, run.seed)
        record_episode(out_dir / "recording.rrd", env.sim.models[0], frames, env.references()[0],
                       env.rewards.names, summary)
    finally:
        env.close()
    summary["recording"] = "recording.rrd"
    atomic_write_json(out_dir / "summary.json", summary)
    return summary


@TASKS.register("rollout")
def rollout_task(cfg: DictConfig, out_dir: Path) -> dict:
    if cfg.env is None or cfg.reward is None:
        raise ConfigError("task=rollout needs env and reward configs (+env=<robot> +reward=reference)")
    run = rl_run(cfg)
    provider = rl_provider(cfg, run)
    lo, hi = provider.speed_range
    if cfg.speed is not None and not lo - 1e-9 <= cfg.speed <= hi + 1e-9:
        raise ConfigError(f"speed={cfg.speed} is outside the reference library's range [{lo:g}, {hi:g}]")
    summary = record_rollout(run, provider, out_dir, policy=str(cfg.get("policy") or "zero"),
                             speed=None if cfg.speed is None else float(cfg.speed))
    print(f"rollout ({cfg.policy or 'zero'} policy, speed {summary.get('speed')}): {summary.get('steps')} steps, "
          f"{summary.get('termination_reason')}, return {summary.get('return', float('nan')):.3f}, "
          f"{summary.get('policy_steps_per_second', float('nan')):.0f} policy steps/s -> {out_dir}")
    return summary
