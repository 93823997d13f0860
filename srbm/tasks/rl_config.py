"""The RL commands' side of the edge: the composed config turned into plain data once
(:func:`rl_run`), its values checked once (:func:`check_rl_run`, :mod:`srbm.checks`), and the
reference library loaded for it (:func:`rl_provider`). Everything below (``srbm.rl``,
``srbm.env``) takes the :class:`~srbm.rl.inputs.RLRun` and never sees Hydra.
"""

from __future__ import annotations

from omegaconf import DictConfig, OmegaConf

from srbm import checks
from srbm.errors import ConfigError
from srbm.rl.inputs import RLRun


def require_groups(cfg: DictConfig, task: str, *groups: str) -> None:
    """A one-line error naming the config groups ``task`` needs and ``cfg`` lacks."""
    missing = [g for g in groups if cfg.get(g) is None]
    if missing:
        raise ConfigError(f"task={task} needs the config groups {', '.join(missing)} "
                          f"(e.g. {' '.join(f'+{g}=...' for g in missing)})")


def rl_run(cfg: DictConfig) -> RLRun:
    """The composed config as an :class:`RLRun`: the one DictConfig -> plain conversion."""
    return RLRun.from_plain(OmegaConf.to_container(cfg, resolve=True))


def check_rl_run(run: RLRun) -> None:
    """The values of the env, randomization and reward groups (one-line config errors)."""
    checks.check_env(run.env)
    checks.check_randomization(run.randomization)
    checks.check_env_events(run.env, run.randomization)
    checks.check_reward(run.reward)
    checks.check_train(run.train)


def rl_provider(cfg: DictConfig, run: RLRun):
    """Check the run's values, then load (or build) the reference library and check the
    commanded speeds against it."""
    from srbm.env.start_states import reference_has_fullbody
    from srbm.tasks.reference import load_provider

    check_rl_run(run)
    provider = load_provider(cfg)
    mode = str((run.env.get("init") or {}).get("mode", "reference"))
    if mode != "standing" and not reference_has_fullbody(provider):
        raise ConfigError(f"env.init.mode={mode} starts episodes on the reference, but the library at "
                          f"{cfg.reference.dir} has no full-body states; rebuild it with `python -m srbm "
                          f"library={cfg.reference.library} library.overwrite=true` or pass env.init.mode=standing")
    centre = str((run.env.get("pd") or {}).get("centre", "standing"))
    if centre != "standing" and not reference_has_fullbody(provider):
        raise ConfigError(f"env.pd.centre={centre} offsets actions from the reference's joint angles, but the "
                          f"library at {cfg.reference.dir} has no full-body states; rebuild it with `python -m srbm "
                          f"library={cfg.reference.library} library.overwrite=true` or pass env.pd.centre=standing")
    library_name = str(cfg.reference.get("library") or cfg.reference.dir)
    checks.check_command_range(run.env, provider.speed_range, library_name)
    if cfg.get("task") == "train":
        checks.check_eval_speeds(run.train.eval, provider.speed_range, library_name)
    return provider
