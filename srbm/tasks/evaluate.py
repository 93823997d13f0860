"""``task=eval``: a trained policy's tracking errors, episode statistics and recordings.

    python -m srbm task=eval checkpoint=RUN_DIR speed=2.0   # else train.eval.speeds

The work is :func:`srbm.rl.evaluate.evaluate_checkpoint`; this command checks the config, loads
the reference library, writes ``summary.json`` and prints the table.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from srbm.errors import ConfigError
from srbm.io import atomic_write_json
from srbm.tasks import TASKS
from srbm.tasks.rl_config import require_groups, rl_provider, rl_run


@TASKS.register("eval")
def eval_task(cfg: DictConfig, out_dir: Path) -> dict:
    require_groups(cfg, "eval", "train", "env", "randomization")
    if not cfg.get("checkpoint"):
        raise ConfigError("task=eval needs checkpoint=PATH (a checkpoint.pt or a training run directory)")
    from srbm.rl.evaluate import evaluate_checkpoint, format_results

    run = rl_run(cfg)
    provider = rl_provider(cfg, run)
    speed = run.config.get("speed")
    speeds = [float(speed)] if speed is not None else [float(s) for s in run.train.eval.speeds]
    summary = evaluate_checkpoint(run, str(cfg.checkpoint), speeds, Path(out_dir), provider)
    atomic_write_json(Path(out_dir) / "summary.json", summary)
    print(format_results(summary["results"]))
    return summary
