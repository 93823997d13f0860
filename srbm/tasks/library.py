"""`task=library` (``python -m srbm library=run_speeds``): a warm-started, resumable sweep.

The edge of :mod:`srbm.library_build`: it reads the composed config, checks what only the
config can get wrong (a parameter the maneuver cannot be swept over, a duration schedule the
problem refuses) and hands the builder plain data, a :class:`~srbm.library_build.LibraryBuild`,
the built problem and the full-body step.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from srbm.library_build import LibraryBuild, build_library, entry_durations, library_identity, sweep_values
from srbm.tasks import TASKS, ConfigError
from srbm.tasks.fullbody import FullBodyStep, fullbody_identity
from srbm.tasks.joins import maneuver_join, running_joins
from srbm.tasks.maneuver_config import build_problem

IDENTITY_GROUPS = ("maneuver", "library", "constraints", "robot", "objective")   # what library_identity reads


def library_dir(cfg: DictConfig) -> Path:
    from hydra.utils import get_original_cwd

    directory = Path(cfg.library.dir)
    if not directory.is_absolute():
        try:
            directory = Path(get_original_cwd()) / directory
        except ValueError:  # not under a Hydra run (tests calling the function directly)
            directory = directory.resolve()
    return directory


def identity(cfg: DictConfig, values, joins=None) -> dict:
    """The library identity (:func:`srbm.library_build.library_identity`) of a composed config
    (``joins``: the running library a joined maneuver joins, srbm.gait_join.RunningJoins)."""
    groups = {g: OmegaConf.to_container(cfg[g], resolve=True) for g in IDENTITY_GROUPS if cfg.get(g) is not None}
    return library_identity(groups, values, fullbody=fullbody_identity(cfg),
                            join=joins.identity() if joins is not None else None)


def entry_joins(cfg: DictConfig, parameter: str, values):
    """``value -> ManeuverJoin`` for a joined maneuver's entries (None for one that joins nothing):
    the running states at the entry's speeds (from the swept value and the maneuver's settings),
    every value checked against the running library before any solve."""
    joins = running_joins(cfg)
    if joins is None:
        return None, None
    at = {float(v): maneuver_join(joins, cfg, {parameter: float(v)}) for v in values}
    return joins, lambda value: at[float(value)]


@TASKS.register("library")
def library_task(cfg: DictConfig, out_dir: Path) -> dict:
    lib = cfg.library
    if lib is None or not lib.get("parameter"):
        raise ConfigError("task=library needs a library config, e.g. library=run_speeds")
    settings = OmegaConf.to_container(lib, resolve=True)
    values = sweep_values(settings)
    directory = library_dir(cfg)
    problem = build_problem(cfg)
    names = problem.maneuver.parameter_names
    if not any(n.split(".", 1)[1] == lib.parameter for n in names):
        raise ConfigError(f"{cfg.maneuver.name!r} cannot be swept over {lib.parameter!r}; "
                          f"its sweepable parameters: {sorted({n.split('.', 1)[1] for n in names})}")
    for value in values:
        entry_durations(problem, settings.get("durations"), value)  # a bad duration schedule fails before any solve
    joins, join_of = entry_joins(cfg, lib.parameter, values)
    build = LibraryBuild(
        name=lib.name, parameter=lib.parameter, maneuver=cfg.maneuver.name, values=values, directory=directory,
        identity=identity(cfg, values, joins), config_yaml=OmegaConf.to_yaml(cfg, resolve=True),
        durations=settings.get("durations"), joins=join_of, warm_start=bool(lib.get("warm_start", True)),
        retry_cold=bool(lib.get("retry_cold", True)), overwrite=bool(lib.get("overwrite", False)),
        lock_timeout_s=float(lib.get("lock_timeout_s", 600.0)),
        plots=bool(cfg.output.plots), recording=bool(cfg.output.recording))
    return build_library(build, problem, out_dir, make_fullbody=lambda: FullBodyStep(cfg))
