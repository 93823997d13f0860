"""The running state a joined maneuver (``joined_turn``) starts and ends in, for `task=solve` and
`task=library`: read from the running reference the environment serves (``reference.library``
at ``reference.dir``, built on first use), so that a turn and the running it is spliced into
come from the same library (srbm.gait_join)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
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


@dataclass(frozen=True)
class ManeuverJoin:
    """The running states a joined maneuver's (first) joined segment meets: its NLP boundary
    values (``join_*``, and a speed change's ``end_join_*``) and the full-body start (``qpos``)."""

    values: dict[str, float]
    qpos: np.ndarray | None

    def parameters(self) -> dict[str, float]:
        return dict(self.values)


def maneuver_join(joins: RunningJoins, cfg: DictConfig, overrides: dict | None = None) -> ManeuverJoin:
    """The joins of the maneuver's (first) joined segment, its settings updated by ``overrides``
    (a library entry's swept value): at each speed its kind joins
    (:meth:`srbm.to.maneuvers.joined_turn.JoinedTurn.joined_speeds`), a ConfigError outside the
    running library's speeds."""
    segment = dict(joined_segments(cfg)[0])
    kind = SEGMENTS.get(segment["kind"])
    settings = {**dataclasses.asdict(kind.Settings()), **segment, **(overrides or {})}
    lead = FEET[settings["lead"]]
    values, qpos = {}, None
    for prefix, speed in kind.joined_speeds(settings).items():
        join = join_at(joins, speed, lead)
        values.update({prefix + name: v for name, v in join.parameters().items()})
        qpos = join.qpos if prefix == "" else qpos
    return ManeuverJoin(values, qpos)
