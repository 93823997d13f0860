"""The running state a joined maneuver (``joined_turn``) starts and ends in, for `task=solve` and
`task=library`: read from the running reference the environment serves (``reference.library``
at ``reference.dir``, built on first use), so that a turn and the running it is spliced into
come from the same library (srbm.gait_join)."""

from __future__ import annotations

from omegaconf import DictConfig

from srbm.gait_join import FEET, GaitJoin, RunningJoins
from srbm.tasks import ConfigError
from srbm.tasks.maneuver_config import segments_of
from srbm.tasks.reference import load_provider
from srbm.to.maneuvers import SEGMENTS


def joined_segments(cfg: DictConfig) -> list[dict]:
    """The maneuver's segments that join another gait (their kind has boundary parameters)."""
    return [s for s in segments_of(cfg.maneuver) if SEGMENTS.get(s.get("kind")).boundary_parameters]


def running_joins(cfg: DictConfig) -> RunningJoins | None:
    """The running library's joins, or None for a maneuver that joins nothing."""
    if not joined_segments(cfg):
        return None
    try:
        return RunningJoins(load_provider(cfg))
    except ValueError as exc:
        raise ConfigError(f"reference.library={cfg.reference.library}: {exc}") from None


def join_at(joins: RunningJoins, speed: float, lead: int) -> GaitJoin:
    """The join at ``speed`` at foot ``lead``'s touch-down; a speed the running library does not
    cover is a ConfigError."""
    try:
        return joins.at(speed, lead)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def join_point(cfg: DictConfig) -> tuple[float, int]:
    """``(speed, lead foot)`` where a maneuver joins running: its (first) joined segment's."""
    segment = joined_segments(cfg)[0]
    defaults = SEGMENTS.get(segment["kind"]).Settings()
    return float(segment.get("speed", defaults.speed)), FEET[segment.get("lead", defaults.lead)]
