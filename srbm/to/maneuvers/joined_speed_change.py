"""A change of running speed that joins the running gait at both ends (ours, issues 23 and 24).

The environment's speed commands (srbm/env/commands.py) ramp the reference through steady
running gaits, so while the commanded speed falls the reference's feet stand where steady running
at each speed puts them, never a braking step ahead of the CoM. A joined speed change is the
step the TO would take: it starts in the running cycle's state at a touch-down of its ``lead``
foot at ``speed`` and ends in the running cycle's state at the same touch-down at
``end_speed`` (:class:`srbm.gait_join.GaitJoin`; the end's values are the NLP parameters
``end_join_*``, :data:`srbm.gait_join.END_PARAMETERS`), over ``steps`` single stances. Its
constraints are the joined turn's (:mod:`.joined_turn`) with the angle 0 and the end read from
the second join: the first stance placed as running at ``speed`` places it, the last stance a
running step at ``end_speed`` (its foot lifting off where that running lifts it off), the
lead foot landing at the end where that running lands it. So an environment can splice running
at v -> speed change -> running at v', at the phase it left.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from srbm.gait_join import END_PARAMETERS, END_PREFIX, PARAMETERS
from srbm.to.maneuvers.base import SEGMENTS, ModeGuess
from srbm.to.maneuvers.joined_turn import JoinedTurn


@SEGMENTS.register("joined_speed_change")
class JoinedSpeedChange(JoinedTurn):
    """Running at ``speed`` into running at ``end_speed`` over ``steps`` single stances."""

    kind_name = "joined_speed_change"
    parameters = ("speed", "end_speed")
    boundary_parameters = PARAMETERS + END_PARAMETERS
    end_parameter_prefix = END_PREFIX

    @dataclass
    class Settings:
        speed: float = 3.0                  # the running speed it starts in, m/s
        end_speed: float = 0.5              # the running speed it ends in, m/s
        # single stances, even (the lead foot's first, the other's last, as a joined turn's).
        # Measured (Cassie, 3.0 <-> 0.5 m/s): 2 have no solution even for 3.0 -> 2.5 (the first
        # stance stands where running at the start speed puts it, the second lifts off where running
        # at the end speed lifts it off); 4 take 3.0 -> 0.5 in 1.0 s at 0.25 s stances and in 1.27 s
        # at the running cadence (conf/library/speed_changes.yaml), feasible on the full body
        steps: int = 4
        lead: str = "left"                  # the foot whose touch-down it starts and ends at
        # s; with the default objective every stance sits on the lower bound
        stance_duration: list[float] = field(default_factory=lambda: [0.25, 0.5])
        # [speed m/s, min s, max s] rows (run_speeds' library.durations): stance i of n is bounded
        # by the rows at speed + (end_speed - speed)(i + 1/2)/n (linear between rows, clamped at
        # the ends), so the change steps at the cadence running has at the speeds it passes;
        # None: stance_duration for every stance
        cadence: Optional[list[list[float]]] = None
        min_height: Optional[float] = None  # m, p_z at every knot; None: off
        max_height: Optional[float] = None
        # m, CoM-to-stance-foot in the stances between the first and the last (whose ends are
        # running's); None: only the leg_length term's L_max. Measured (library=speed_changes
        # end_speed=0.5, L_max 0.98 m): with L_max alone every stance begins at full reach and the
        # retargeted CoM misses the SRBM's by 5.3-7.3 mm there at 0.7-2.3 m/s (tolerance 5 mm)
        inner_leg_length_max: Optional[float] = 0.97

    @staticmethod
    def joined_speeds(settings) -> dict[str, float]:
        return {"": float(settings["speed"]), END_PREFIX: float(settings["end_speed"])}

    def duration_bounds(self, params, bounds):
        rows = self.opt("cadence")
        if not rows:
            return bounds
        table = np.array(sorted((float(r[0]), float(r[1]), float(r[2])) for r in rows))
        v0, v1, n = float(params["speed"]), float(params["end_speed"]), len(bounds)
        out = []
        for i in range(n):
            v = v0 + (v1 - v0) * (i + 0.5) / n
            out.append((float(np.interp(v, table[:, 0], table[:, 1])), float(np.interp(v, table[:, 0], table[:, 2]))))
        return out

    def headings(self, params, h0) -> list:
        return [h0] * int(self.opt("steps"))

    def end_heading(self, params, h0):
        return h0

    def guess_height(self, params) -> float:
        return 0.5 * (float(params["join_z"]) + float(params[END_PREFIX + "join_z"]))

    def guess(self, params, start, knots) -> list[ModeGuess]:
        v0, v1, h0 = float(params["speed"]), float(params["end_speed"]), float(start.heading)
        lo, hi = self.opt("stance_duration")
        duration = float(np.clip(0.36 - 0.04 * 0.5 * (v0 + v1), lo, hi))
        total = duration * int(self.opt("steps"))
        accel = (v1 - v0) / total
        z = self.guess_height(params)
        t0, p0 = start.time, np.array([start.position[0], start.position[1], z])
        direction = np.array([math.cos(h0), math.sin(h0), 0.0])

        def sketch(t):
            s = min(max(t - t0, 0.0), total)
            return (p0 + (v0 * s + 0.5 * accel * s * s) * direction, (v0 + accel * s) * direction,
                    accel * direction, h0, 0.0)

        return self.stepping_guess(duration, start, knots, sketch)

