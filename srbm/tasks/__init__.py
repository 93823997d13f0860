"""What `python -m srbm task=<name>` runs: a registry of task functions ``(cfg, out_dir) -> dict``."""

from __future__ import annotations

from srbm.errors import ConfigError  # noqa: F401  (re-exported: tasks raise it)
from srbm.registry import Registry

TASKS: Registry = Registry("task")


def load_tasks() -> None:
    """Import the modules that register tasks (optional ones may be absent)."""
    import importlib

    for module in ("srbm.tasks.solve", "srbm.tasks.library", "srbm.tasks.rollout", "srbm.tasks.train",
                   "srbm.tasks.evaluate", "srbm.tasks.compare", "srbm.tasks.publish", "srbm.tasks.robustness"):
        try:
            importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name and module.startswith(exc.name):
                continue
            raise
