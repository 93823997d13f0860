"""Independent re-check of ``joined_speed_change`` (ours, issues 23 and 24), in NumPy: the start
in the running state at ``speed``, the end in the one at ``end_speed`` (the ``join_*`` and
``end_join_*`` values the solve recorded with the segment's settings), no heading change; the
middle stances' leg length as JoinedTurnCheck checks it (inner_leg_length_max)."""

from __future__ import annotations

from srbm.gait_join import END_PREFIX
from srbm.to.maneuvers.checking import MANEUVER_CHECKS
from srbm.to.maneuvers.joined_turn_check import JoinedTurnCheck


@MANEUVER_CHECKS.register("joined_speed_change")
class JoinedSpeedChangeCheck(JoinedTurnCheck):
    end_prefix = END_PREFIX

    @staticmethod
    def end_heading(settings, h0) -> float:
        return h0

