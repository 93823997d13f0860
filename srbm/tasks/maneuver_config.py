"""Turn the composed Hydra config into the inputs of :class:`ManeuverProblem`."""

from __future__ import annotations

from omegaconf import DictConfig, OmegaConf

from srbm import checks
from srbm.config import ALIASES
from srbm.tasks import ConfigError
from srbm.to.maneuvers import SEGMENTS
from srbm.to.backends.cache import cached_problem
from srbm.to.problem import ManeuverProblem, robot_params
from srbm.registry import UnknownName


def segments_of(maneuver_cfg) -> list[dict]:
    m = OmegaConf.to_container(maneuver_cfg, resolve=True)
    kind = m.pop("kind")
    m.pop("name", None)
    m.pop("knots", None)
    if kind == "sequence":
        return [dict(s) for s in m["segments"]]
    return [dict(m, kind=kind)]


def check_aliases(cfg: DictConfig) -> None:
    """A top-level parameter the maneuver does not have is an error, not silently ignored."""
    try:
        segments = segments_of(cfg.maneuver)
    except Exception as exc:  # interpolation/type errors from the user's overrides
        raise ConfigError(f"maneuver config: {exc}") from None
    accepted = set()
    for seg in segments:
        try:
            seg_cls = SEGMENTS.get(seg.get("kind"))
        except UnknownName as exc:
            raise ConfigError(str(exc)) from None
        accepted |= set(seg_cls.parameters) | set(seg_cls.options())
    for alias in ALIASES:
        if cfg.get(alias) is not None and alias not in accepted:
            raise ConfigError(f"maneuver {cfg.maneuver.name!r} has no parameter {alias!r} "
                              f"(it takes: {', '.join(sorted(a for a in accepted if a in ALIASES))})")


def build_problem(cfg: DictConfig) -> ManeuverProblem:
    check_aliases(cfg)
    robot_cfg = OmegaConf.to_container(cfg.robot, resolve=True)
    constraints = OmegaConf.to_container(cfg.constraints, resolve=True)
    solver = OmegaConf.to_container(cfg.solver, resolve=True)
    checks.check_robot(robot_cfg)
    checks.check_maneuver(cfg.maneuver.knots, segments_of(cfg.maneuver), "maneuver")
    checks.check_constraints(constraints)
    robot = robot_params(robot_cfg)
    try:
        # one build per structure and process (srbm.to.backends.cache): a library, a bench or a
        # multirun over speed/height/... reuses the NLP and its solver objects
        return cached_problem(cfg.maneuver.name, segments_of(cfg.maneuver), int(cfg.maneuver.knots),
                              robot, constraints, solver,
                              objective=OmegaConf.to_container(cfg.objective, resolve=True) if cfg.get("objective") else None)
    except (ValueError, UnknownName) as exc:
        raise ConfigError(str(exc)) from None
