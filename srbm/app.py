"""The Hydra application behind `python -m srbm`."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException

from srbm.config import register_configs
from srbm.registry import UnknownName
from srbm.tasks import TASKS, ConfigError, load_tasks

CONFIG_DIR = str(Path(__file__).resolve().parent.parent / "conf")

register_configs()


def run_task(cfg: DictConfig, out_dir: Path) -> dict:
    load_tasks()
    return TASKS.get(cfg.task)(cfg, out_dir)


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="config")
def main(cfg: DictConfig) -> dict | None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    try:
        return run_task(cfg, out_dir)
    except (ConfigError, UnknownName, OmegaConfBaseException) as exc:
        print(f"srbm: config error: {exc}".splitlines()[0] if isinstance(exc, OmegaConfBaseException)
              else f"srbm: config error: {exc}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print("srbm: interrupted; finished outputs are kept in " + str(out_dir), file=sys.stderr)
        sys.exit(130)
