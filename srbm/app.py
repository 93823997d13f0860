"""The Hydra application behind `python -m srbm`.

Every expected failure is one line on stderr and an exit code from :mod:`srbm.errors`; a task
that returns a summary holding NaN or inf fails too (exit 3), whatever the task thought.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException

from srbm.config import register_configs
from srbm.errors import ConfigError, NotConverged, SrbmError
from srbm.registry import UnknownName
from srbm.tasks import TASKS, load_tasks

from srbm.config import CONFIG_DIR  # noqa: E402  (conf/ beside the package)

register_configs()


def run_task(cfg: DictConfig, out_dir: Path) -> dict:
    load_tasks()
    return TASKS.get(cfg.task)(cfg, out_dir)


def non_finite(tree, path: str = "") -> str | None:
    """The dotted key of the first NaN/inf number in a summary, or None."""
    if isinstance(tree, dict):
        items = tree.items()
    elif isinstance(tree, (list, tuple)):
        items = enumerate(tree)
    else:
        if isinstance(tree, float) and not math.isfinite(tree):
            return path or "<result>"
        return None
    for key, value in items:
        found = non_finite(value, f"{path}.{key}" if path else str(key))
        if found:
            return found
    return None


def one_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def execute(cfg: DictConfig, out_dir: Path) -> tuple[int, dict | None]:
    """Run the task; ``(exit code, summary)``. Expected failures print one line on stderr."""
    try:
        summary = run_task(cfg, out_dir)
        bad = non_finite(summary)
        if bad:
            raise NotConverged(f"the result holds a non-finite number at {bad} (see {out_dir}/summary.json)")
        return 0, summary
    except SrbmError as exc:
        print(f"srbm: {exc.label}: {one_line(exc)}", file=sys.stderr)
        return exc.exit_code, None
    except (UnknownName, OmegaConfBaseException) as exc:
        print(f"srbm: {ConfigError.label}: {one_line(exc)}", file=sys.stderr)
        return ConfigError.exit_code, None
    except KeyboardInterrupt:
        print("srbm: interrupted; finished outputs are kept in " + str(out_dir), file=sys.stderr)
        return 130, None


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="config")
def main(cfg: DictConfig) -> dict | None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    code, summary = execute(cfg, Path(HydraConfig.get().runtime.output_dir))
    if code:
        sys.exit(code)
    return summary
