"""Training throughput: environment steps per second of the PPO loop at the default config.

    python -m srbm.bench.train_throughput [--iterations 2] [--json out.json] [OVERRIDE ...]

Runs the real trainer (``srbm.rl.trainer.Trainer``, configs composed by Hydra from ``conf/`` as
``python -m srbm task=train`` would, plus any Hydra overrides given, e.g.
``train.frames_per_iteration=10000 train.collector.envs_per_worker=8``) for ``--iterations``
iterations with the Rerun log, evaluations and checkpoints off, in a temporary directory, and
reports per iteration the collection time, the update time (GAE + the minibatch epochs) and the
steps per second, plus the budget a given wall time buys. The first iteration includes starting
the worker processes (about 5-10 s); the last row is the steady state.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from srbm.io import atomic_write_json

REPO = Path(__file__).resolve().parents[2]


def compose(overrides: list[str]):
    """The training config: the defaults conf/config.yaml lacks (``+group=``) before ``overrides``."""
    from omegaconf import OmegaConf

    from srbm.bench.solve import compose as compose_config

    defaults = OmegaConf.load(REPO / "conf/config.yaml").get("defaults", [])
    groups = {next(iter(d)) for d in defaults if hasattr(d, "keys")}
    base = [f"{'' if g in groups else '+'}{g}={v}" for g, v in
            (("train", "ppo"), ("reward", "reference"), ("randomization", "paper"))   # env: the robot's
            if not any(o.lstrip("+").startswith(f"{g}=") for o in overrides)]
    return compose_config(["task=train", *base, *overrides])


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=2)
    parser.add_argument("--json", default=None, help="write the results here")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides (train.collector.workers=4 ...)")
    args = parser.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    overrides = ["train.rerun=false", "train.eval.every=-1", "train.checkpoint_every=1000000",
                 "train.progress=false", *args.overrides]
    cfg = compose(overrides)
    from srbm.rl.collector import worker_count
    from srbm.rl.trainer import Trainer
    from srbm.tasks.reference import load_provider
    from srbm.tasks.rl_config import rl_run

    provider = load_provider(cfg)
    with tempfile.TemporaryDirectory(prefix="srbm-bench-train-") as tmp:
        trainer = Trainer(rl_run(cfg), Path(tmp), provider)
        # the bench's own iterations, also from a checkpoint's (train.init_from) iteration count
        first, history = trainer.iteration, len(trainer.rows)
        trainer.iterations = first + args.iterations
        start = time.perf_counter()
        trainer.run()
        total = time.perf_counter() - start
        rows = trainer.rows[history:]
    keys = ("iteration", "collect_s", "update_s", "gae_s", "iteration_s", "steps_per_s", "collect_steps_per_s",
            "minibatches", "adam_steps", "sgd_units", "padding_fraction", "epochs", "mean_episode_length")
    result = {
        "robots": trainer.robots, "workers": worker_count(cfg.train.collector), "kind": str(cfg.train.collector.kind),
        "engine": str(cfg.train.sgd.engine),
        "envs_per_worker": int(cfg.train.collector.envs_per_worker),
        "frames_per_iteration": trainer.frames_per_iteration, "iterations": args.iterations,
        "total_s_with_startup": total, "rows": [{k: r.get(k) for k in keys} for r in rows],
        "cpu_count": os.cpu_count(), "overrides": args.overrides,
    }
    steady = rows[-1]
    result["steady_steps_per_s"] = steady["steps_per_s"]
    print(f"{trainer.robots} robots ({result['workers']} workers x {result['envs_per_worker']}), "
          f"{trainer.frames_per_iteration} steps per iteration, {os.cpu_count()} CPUs")
    print(f"{'it':>3} {'collect s':>10} {'update s':>9} {'(GAE s)':>8} {'total s':>8} {'steps/s':>8} "
          f"{'collect steps/s':>16} {'Adam steps':>10} {'units':>6} {'padding':>8}")
    for r in rows:
        print(f"{int(r['iteration']):3d} {r['collect_s']:10.1f} {r['update_s']:9.1f} {r['gae_s']:8.1f} "
              f"{r['iteration_s']:8.1f} "
              f"{r['steps_per_s']:8.0f} {r['collect_steps_per_s']:16.0f} {int(r.get('adam_steps', 0)):10d} "
              f"{int(r.get('sgd_units', 0)):6d} {r.get('padding_fraction', 0.0):8.2f}")
    sps = steady["steps_per_s"]
    for budget in (1e6, 1e7, 2.5e7):
        print(f"  {budget:.1e} steps per run -> {budget / sps / 3600:6.1f} h per run at {sps:.0f} steps/s")
    if args.json:
        atomic_write_json(args.json, result)
    return result


if __name__ == "__main__":
    main()
