"""Independent re-check of ``joined_speed_change`` (ours, issues 23 and 24), in NumPy: the start
in the running state at ``speed``, the end in the one at ``end_speed`` (the ``join_*`` and
``end_join_*`` values the solve recorded with the segment's settings), no heading change."""

from __future__ import annotations

import numpy as np

from srbm.gait_join import END_PREFIX
from srbm.to.maneuvers.checking import MANEUVER_CHECKS, positive_part
from srbm.to.maneuvers.joined_turn_check import JoinedTurnCheck


@MANEUVER_CHECKS.register("joined_speed_change")
class JoinedSpeedChangeCheck(JoinedTurnCheck):
    end_prefix = END_PREFIX

    @staticmethod
    def end_heading(settings, h0) -> float:
        return h0

    @staticmethod
    def check(tr, part) -> dict[str, float]:
        out = JoinedTurnCheck.check(tr, part)
        limit = part.settings.get("inner_leg_length_max")
        if limit is not None:   # the stances between the first and the last
            excess = []
            for sl in part.slices[1:-1]:
                knots = np.arange(sl.start, sl.stop)
                feet = np.flatnonzero(tr.contact[sl.start])
                lengths = np.linalg.norm(tr.p[knots, None, :] - tr.foot_pos[knots][:, feet, :], axis=2)
                excess.append(positive_part(lengths - float(limit)))
            out[f"{part.tag}.inner_leg_length"] = max(excess, default=0.0)
        return out
