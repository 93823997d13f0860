"""Where a PPO iteration's time goes: collection and update, TorchRL path against the lean one.

    python -m srbm.bench.train_profile [--steps 400] [--update-steps 1600] [--json F] [OVERRIDE ...]
    python -m srbm.bench.train_profile train.init_from=policies/run_reference.pt env.pd.centre=reference_feedforward

Overrides are the training command's (Hydra), as for ``srbm.bench.train_throughput``; the second
line is the trained case (long episodes, as late in training).

* Collection, in this process, one worker's robots (``train.collector.envs_per_worker``):
  ``--steps`` batched steps of TorchRL's ``step_and_maybe_reset`` with the TensorDict policy (what
  a ``multi_sync`` worker runs) and of the lean worker loop (:class:`srbm.rl.lean_collector.Rollout`),
  each timed bare (steps per second) and once under ``cProfile``, its own time summed into the
  categories of :data:`CATEGORIES` by the file and function that spent it.
* Update, on one batch of all robots x ``--update-steps`` steps collected by TorchRL's
  ``Collector`` in this process (with every step's recurrent state, which the ``torchrl`` engine
  needs): both engines under ``cProfile``, one thread (``parallel_networks`` off, so the critic's
  work is seen), then the grouped engine bare with its threads on.

cProfile adds a cost to every Python call, so the Python-heavy categories read high; the bare
rates are the real ones.
"""

from __future__ import annotations

import argparse
import copy
import cProfile
import dataclasses
import os
import pstats
import tempfile
import time
from pathlib import Path

import torch

from srbm.io import atomic_write_json

# (category, substrings of "file:function"); the first match wins, the rest is "other Python"
CATEGORIES = (
    ("physics (mj_step)", ("mj_step",)),
    ("backward pass", ("run_backward",)),
    ("LSTM forward", ("torch.lstm", "method 'lstm'")),
    ("optimizer (clip, Adam)", ("optim/", "clip_grad", "get_total_norm", "_foreach")),
    ("reading state (contacts, kinematics)", ("srbm/env/sim.py", "mj_kinematics", "mj_comPos", "mj_comVel",
                                              "mj_subtreeVel", "mj_contactForce", "mj_forward")),
    ("rewards", ("srbm/env/rewards.py",)),
    ("terminations", ("srbm/env/terminations.py",)),
    ("reference lookup", ("looped_reference.py", "srbm/library.py", "srbm/trajectory.py", "srbm/rotations.py")),
    ("resets (start states, randomization)", ("start_states.py", "randomization.py", "mj_resetData",
                                              "mj_setConst", "_reset_robot")),
    ("observation", ("_observe",)),
    ("TorchRL / tensordict", ("torchrl/", "tensordict/")),
    ("policy (torch modules)", ("torch/nn/", "torch/distributions", "srbm/rl/models.py", "built-in method torch",
                                "method 'sample'", "_C._nn")),
    ("GAE and minibatching", ("srbm/rl/minibatch.py", "srbm/rl/grouped_update.py", "objectives/value")),
    ("loss", ("srbm/rl/loss.py",)),
)


def categorize(profile: cProfile.Profile) -> dict[str, float]:
    """Own time per category, largest first; ``other Python`` is split out in ``other: ...``
    entries for its five largest functions."""
    stats = pstats.Stats(profile)
    out: dict[str, float] = {}
    other: dict[str, float] = {}
    for (file, _line, func), (_cc, _nc, tottime, _ct, _callers) in stats.stats.items():
        where = f"{file}:{func}".replace(os.sep, "/")
        name = next((cat for cat, keys in CATEGORIES if any(k in where for k in keys)), "other Python")
        out[name] = out.get(name, 0.0) + tottime
        if name == "other Python":
            short = f"{Path(file).name}:{func}" if file != "~" else func
            other[short] = other.get(short, 0.0) + tottime
    out = dict(sorted(out.items(), key=lambda kv: -kv[1]))
    for func, sec in sorted(other.items(), key=lambda kv: -kv[1])[:5]:
        out[f"  other: {func}"] = sec
    return out


def _profiled(fn) -> tuple[dict[str, float], float]:
    profile = cProfile.Profile()
    start = time.perf_counter()
    profile.enable()
    fn()
    profile.disable()
    return categorize(profile), time.perf_counter() - start


def collection(trainer, robots: int, steps: int) -> dict:
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from srbm.rl.lean_collector import Rollout, allocate

    env = trainer.factory(num_envs=robots, seed=1, seed_torch=False)
    policy = trainer.models.collect_policy
    state = {"td": env.reset()}

    def torchrl_steps(n):
        with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
            td = state["td"]
            for _ in range(n):
                _, td = env.step_and_maybe_reset(policy(td))
            state["td"] = td

    base = trainer.factory(num_envs=robots, seed=1, seed_torch=False).base_env
    rollout = Rollout(base, trainer.models, 1, step_critic=bool(trainer.tcfg.collector.critic_in_collection))
    buf = allocate(robots, steps, trainer.obs_dim, base.num_motors, base.rewards.names, rollout.state_shapes())
    out = {}
    for name, run in (("torchrl", torchrl_steps), ("lean", lambda n: rollout.collect(buf, n))):
        run(min(steps, 20))
        start = time.perf_counter()
        run(steps)
        bare = time.perf_counter() - start
        cats, profiled = _profiled(lambda: run(steps))
        out[name] = {"steps_per_s": robots * steps / bare, "ms_per_batched_step": 1e3 * bare / steps,
                     "profiled_s": profiled, "categories_s": cats}
    out["lean_over_torchrl"] = out["lean"]["steps_per_s"] / out["torchrl"]["steps_per_s"]
    return out


def update(trainer, steps: int) -> dict:
    from torchrl.collectors import Collector

    from srbm.rl.batch import from_torchrl
    from srbm.rl.loss import make_loss, make_optimizer
    from srbm.rl.ppo_update import ppo_update

    env = trainer.factory(num_envs=trainer.robots, seed=2, seed_torch=False)
    collector = Collector(env, trainer.models.collect_policy, frames_per_batch=trainer.robots * steps, total_frames=-1)
    try:
        batch = next(iter(collector)).clone()
    finally:
        collector.shutdown()
        torch.set_num_threads(1)
    models = trainer.models
    keys = [k for c in (models.actor_core, models.critic_core) for k in c.state_keys]
    out = {"batch_steps": batch.numel()}
    for engine, parallel, profiled in (("torchrl", False, True), ("grouped", False, True), ("grouped", True, False)):
        m = copy.deepcopy(models)
        loss = make_loss(dataclasses.asdict(trainer.tcfg.loss), m.actor, m.critic)
        optim = make_optimizer(m.actor, m.critic, **dataclasses.asdict(trainer.tcfg.optim))
        sgd = dataclasses.replace(trainer.tcfg.sgd, engine=engine, parallel_networks=parallel)
        data = from_torchrl(batch.clone(), keys)
        torch.manual_seed(0)
        start = time.perf_counter()
        if profiled:
            cats, _ = _profiled(lambda: out.setdefault("rows", {}).__setitem__(engine, ppo_update(m, loss, optim, data, sgd)))
        else:
            row = ppo_update(m, loss, optim, data, sgd)
            cats = None
        name = f"{engine}{'_parallel' if parallel else ''}"
        out[name] = {"update_s": time.perf_counter() - start, "categories_s": cats}
        if not profiled:
            out[name].update(padding_fraction=row["padding_fraction"], gae_s=row["gae_s"], adam_steps=row["adam_steps"])
    rows = out.pop("rows")
    out["torchrl"].update(padding_fraction=rows["torchrl"]["padding_fraction"], adam_steps=rows["torchrl"]["adam_steps"])
    return out


def main(argv=None) -> dict:
    from srbm.bench.train_throughput import compose

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=400, help="batched collection steps per path")
    parser.add_argument("--update-steps", type=int, default=1600, help="steps per robot of the update's batch")
    parser.add_argument("--json", default=None)
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    cfg = compose(["train.rerun=false", "train.eval.every=-1", "train.progress=false",
                   *args.overrides])
    from srbm.rl.trainer import Trainer
    from srbm.tasks.reference import load_provider
    from srbm.tasks.rl_config import rl_run

    with tempfile.TemporaryDirectory(prefix="srbm-bench-profile-") as tmp:
        trainer = Trainer(rl_run(cfg), Path(tmp), load_provider(cfg))
        result = {"overrides": args.overrides, "cpu_count": os.cpu_count(),
                  "collection": collection(trainer, int(cfg.train.collector.envs_per_worker), args.steps),
                  "update": update(trainer, args.update_steps)}
    for part in ("collection", "update"):
        print(f"== {part}")
        for name, res in result[part].items():
            if not isinstance(res, dict):
                print(f"  {name}: {res:.3g}")
                continue
            head = {k: round(v, 3) for k, v in res.items() if isinstance(v, (int, float))}
            print(f"  {name}: {head}")
            for cat, sec in (res.get("categories_s") or {}).items():
                print(f"      {cat:40s} {sec:8.2f} s")
    if args.json:
        atomic_write_json(args.json, result)
    return result


if __name__ == "__main__":
    main()
