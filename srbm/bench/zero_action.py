"""How long does Cassie survive holding its action centre (a zero action), and how does it fall?

    python -m srbm.bench.zero_action [--centres reference,reference_feedforward] \
        [--speeds 0.5,1,2,3] [--robots 16] [--seed 1] [--json F] [override ...]

For each action centre (``env.pd.centre``, :mod:`srbm.env.actions`) and commanded speed, one
batched environment of ``--robots`` robots composed like the CLI's (``reward=reference``, the
default terminations and randomization, reference start states at random phases; the overrides
apply on top, e.g. ``randomization=none`` or ``reference.dir=...``) steps zero actions until
every robot's first episode has ended (at most ``env.episode_steps``). Reported per case: the
mean episode length, the mean per-step reward, the pelvis height after 8 steps (0.2 s; the
stance-leg sag) and the share of episodes each termination ended. The centres share seeds, so
they start from the same states.
"""

from __future__ import annotations

import argparse
import os
from collections import Counter
from pathlib import Path

import numpy as np
import torch

from srbm.io import atomic_write_json

SAG_STEPS = 8


def survive(cfg, speed: float, robots: int, seed: int) -> dict:
    """One case: ``robots`` robots at ``speed`` under zero actions until each first episode ends."""
    from srbm.env import make_env
    from srbm.env.rollout import POLICIES, run_first_episodes
    from srbm.tasks.rl_config import rl_provider, rl_run

    run = rl_run(cfg)
    provider = rl_provider(cfg, run)
    env_cfg = dict(run.env)
    env_cfg["command"] = dict(env_cfg.get("command") or {}, speed=float(speed))
    env = make_env(env_cfg, run.reward, run.randomization, provider, mjcf=run.mjcf, num_envs=robots,
                   seed=seed, termination_cfg=run.termination)
    reward = np.zeros(robots)
    sag = np.full(robots, np.nan)
    steps = [0]

    def observe(alive: np.ndarray) -> None:
        steps[0] += 1
        reward[:] += alive * env.last_state.reward
        if steps[0] == SAG_STEPS:
            sag[:] = np.where(alive, env.last_state.pelvis_pos[:, 2], np.nan)

    try:
        first = run_first_episodes(env, POLICIES.get("zero")(env), env.episode_steps, observe)
    finally:
        env.close()
    length = first.lengths
    return {"speed": float(speed), "mean_episode_length": float(length.mean()),
            "mean_step_reward": float(reward.sum() / max(length.sum(), 1.0)),
            "pelvis_height_after_8_steps": float(np.nanmean(sag)) if np.isfinite(sag).any() else None,
            "terminations": {name: count / robots for name, count in Counter(first.reasons).items()}}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--centres", default="reference,reference_feedforward")
    ap.add_argument("--speeds", default="0.5,1,2,3")
    ap.add_argument("--robots", type=int, default=16)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", "--out", dest="json", default=None)
    ap.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. randomization=none")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    from srbm.config import compose

    results = []
    for centre in [c for c in args.centres.split(",") if c]:
        cfg = compose(["task=rollout", "reward=reference", f"env.pd.centre={centre}", *args.overrides])
        for speed in [float(s) for s in args.speeds.split(",") if s]:
            row = {"centre": centre, **survive(cfg, speed, args.robots, args.seed)}
            results.append(row)
            ends = ", ".join(f"{k} {100 * v:.0f} %" for k, v in row["terminations"].items())
            print(f"{centre:22s} {speed:4.1f} m/s  length {row['mean_episode_length']:6.1f}  "
                  f"reward/step {row['mean_step_reward']:.3f}  pelvis after 0.2 s "
                  f"{row['pelvis_height_after_8_steps'] or float('nan'):.3f} m  ({ends})", flush=True)
    out = {"robots": args.robots, "seed": args.seed, "overrides": list(args.overrides), "results": results}
    if args.json:
        atomic_write_json(Path(args.json), out)
    return out


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    main()
