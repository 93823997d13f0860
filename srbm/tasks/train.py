"""``task=train`` (paper §V): PPO with an LSTM policy on the Cassie environment.

    python -m srbm task=train reward=reference              # PPO, LSTM policy, table I
    python -m srbm task=train reward=reference_free         # the baseline, everything else equal
    python -m srbm task=train train.resume=RUN_DIR          # continue a run (or a checkpoint.pt)

The work is :class:`srbm.rl.trainer.Trainer`; this command checks the config, loads the
reference library, hands the trainer the config as plain data and writes ``summary.json``.
``task=eval`` and ``task=compare`` are :mod:`srbm.tasks.evaluate` and :mod:`srbm.tasks.compare`.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from srbm.io import atomic_write_json
from srbm.tasks import TASKS
from srbm.tasks.rl_config import require_groups, rl_provider, rl_run


@TASKS.register("train")
def train_task(cfg: DictConfig, out_dir: Path) -> dict:
    require_groups(cfg, "train", "train", "env", "reward", "randomization")
    run = rl_run(cfg)
    provider = rl_provider(cfg, run)     # the config's values are checked first, before torch is imported
    from srbm.rl.trainer import Trainer

    summary = Trainer(run, out_dir, provider).run()
    atomic_write_json(Path(out_dir) / "summary.json", summary)

    def num(value, fmt):
        return "n/a" if value is None else format(value, fmt)

    print(f"srbm: {summary['reward']} seed {summary['seed']}: {summary['iterations']} iterations, "
          f"{summary['env_steps']} env steps, mean episode length {num(summary['mean_episode_length'], '.1f')}, "
          f"{num(summary['steps_per_s'], '.0f')} steps/s -> {out_dir}")
    return summary
