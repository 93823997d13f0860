"""Speed steps through the TO's joined speed changes (issues 23 and 24), not through a ramp of
steady gaits.

Without them (``env.command.transitions: []``, the default) a new goal speed is followed by a
ramp of the commanded speed, the reference switching between steady running references at the
rounded speed (srbm/env/commands.py): its feet always stand where steady running puts them. With
``env.command.transitions``, a list of libraries of ``library=speed_changes`` (each one end
speed, entries over the start speed: srbm/to/maneuvers/joined_speed_change.py), a robot whose goal
moves by more than ``env.command.transition_min`` m/s from its reference's speed gets the speed
change the TO solved instead (:meth:`srbm.env.locomotion_env.LocomotionEnv.request_speed_change`),
into the end speed nearest the goal on the way to it (never past it):

1. running continues until the lead foot's next touch-down (the phase the change starts at);
2. the change into that end speed (the blend of its library's entries around the robot's speed,
   placed on the running reference's CoM and heading), 4 stances, 1.3-1.6 s;
3. running at that end speed, at the phase the change left; what is left to the goal (less than
   the end speeds' spacing) is ramped as without transitions.

The commanded speed the robot is told moves linearly from its speed to the end speed over the
change (held until it starts), so it starts and ends with the reference; in between it runs up
to 0.5 m/s ahead of the reference's CoM while the change's first stance holds its speed
(docs/robustness.md, the plot of srbm/bench/speed_step.py). A robot changing speed
takes no turn and no other speed change until it is done (a turn asked for meanwhile waits, as
one asked for during a turn). A speed outside a library's start speeds, a goal with no end speed
on the way to it, or a change of ``transition_min`` or less is ramped as without transitions.
"""

from __future__ import annotations

from typing import Any, Sequence

from srbm.errors import ConfigError


class SpeedChangeLibraries:
    """The libraries of ``env.command.transitions`` by their end speed, loaded at construction."""

    def __init__(self, paths: Sequence[str] | None) -> None:
        from srbm.library import load_configured

        self.by_end: dict[float, Any] = {}
        self._refs: dict[tuple[float, float], Any] = {}
        for path in list(paths or []):
            lib = load_configured(path, "env.command.transitions", "the speed-change libraries: python -m srbm -m "
                                  "library=speed_changes end_speed=0.5,1.0,1.5,2.0,2.5,3.0")
            segment = lib.entry(0).meta.get("segments", [{}])[0]
            if segment.get("kind") != "joined_speed_change":
                raise ConfigError(f"env.command.transitions: {path} holds {segment.get('kind')!r} entries, "
                                  "not joined speed changes (library=speed_changes)")
            end = round(float(segment["end_speed"]), 6)
            if end in self.by_end:
                raise ConfigError(f"env.command.transitions: two libraries end at {end:g} m/s")
            self.by_end[end] = lib

    def __bool__(self) -> bool:
        return bool(self.by_end)

    @property
    def end_speeds(self) -> list[float]:
        return sorted(self.by_end)

    def toward(self, speed: float, goal: float) -> float | None:
        """The end speed nearest ``goal`` among those from ``speed`` up to ``goal`` (a change never
        overshoots the goal, to be ramped back); None when none lies past ``speed`` on the way."""
        lo, hi = sorted((float(speed), float(goal)))
        ends = [end for end in self.by_end if lo - 1e-9 <= end <= hi + 1e-9 and abs(end - float(speed)) > 1e-9]
        return min(ends, key=lambda end: abs(end - float(goal))) if ends else None

    def covers(self, end: float, speed: float) -> bool:
        lo, hi = self.by_end[end].speed_range
        return lo - 1e-9 <= float(speed) <= hi + 1e-9

    def reference(self, end: float, speed: float):
        """The change from ``speed`` into ``end`` (the blend of the entries around ``speed``), as a
        LoopedReference played once, from its time 0 to its duration."""
        from srbm.looped_reference import LoopedReference

        key = (float(end), round(float(speed), 9))
        ref = self._refs.get(key)
        if ref is None:
            ref = self._refs[key] = LoopedReference(self.by_end[end].interpolate(float(speed)))
            if len(self._refs) > 64:
                self._refs.pop(next(iter(self._refs)))
        return ref
