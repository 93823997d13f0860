"""Independent re-check of ``joined_turn`` (ours, issue 24), in NumPy: both ends in the running
state it joins (the ``join_*`` values the solve recorded with the segment's settings)."""

from __future__ import annotations

import math

import numpy as np

from srbm import rotations
from srbm.gait_join import FEET, GaitJoin
from srbm.to.maneuvers.checking import MANEUVER_CHECKS, abs_max, positive_part
from srbm.to.maneuvers.turn_check import TurnCheck, height_band


def _state(tr, k: int, join: GaitJoin, heading: float, tag: str) -> dict[str, float]:
    """Knot k against the join at ``heading``, per quantity (m, m/s, the orientation error
    quaternion's vector part, rad/s)."""
    q_err = rotations.mul(rotations.conj(join.orientation(heading)), tr.q[k])
    return {f"{tag}_height": abs(tr.p[k, 2] - join.z),
            f"{tag}_orientation": abs_max(rotations.canonical(q_err)[1:]),
            f"{tag}_velocity": abs_max(tr.v[k] - join.velocity(heading)),
            f"{tag}_angular_velocity": abs_max(tr.w[k] - join.w)}


@MANEUVER_CHECKS.register("joined_turn")
class JoinedTurnCheck(TurnCheck):
    """The turn's mode count and end heading; its ends checked against the join."""

    end_prefix = ""        # the end join's parameters: the start's (a speed change's: END_PREFIX)

    @staticmethod
    def check(tr, part) -> dict[str, float]:
        seg, h0, tag = part.settings, part.heading, part.tag
        first, last = part.first_knot, part.last_knot
        check = MANEUVER_CHECKS.get(seg["kind"])
        h1 = check.end_heading(seg, h0)
        lead = FEET[seg["lead"]]
        start, end = GaitJoin.from_parameters(seg, lead), GaitJoin.from_parameters(seg, lead, check.end_prefix)
        out = {}
        if part.first:    # the lead foot's stance first, where running places it
            out.update(_state(tr, first, start, h0, f"{tag}.start"))
            out[f"{tag}.start_foot"] = abs_max(tr.foot_pos[first, lead, :2] - tr.p[first, :2] - start.foot("lead", h0))
            out[f"{tag}.lead_foot"] = float(not tr.contact[first, lead])
        out.update(_state(tr, last, end, h1, f"{tag}.end"))
        out[f"{tag}.end_foot"] = abs_max(tr.foot_pos[last, 1 - lead, :2] - tr.p[last, :2] - end.foot("trail", h1))
        touchdown = part.slices[-1].start         # the last stance's first knot: yaw h1 + trail_yaw
        axis = rotations.to_matrix(tr.q[touchdown])[:2, 0]
        h_td = h1 + end.trail_yaw
        out[f"{tag}.last_touchdown_yaw"] = abs(-math.sin(h_td) * axis[0] + math.cos(h_td) * axis[1])
        out.update(height_band(tr, part))
        out.update(inner_leg_length(tr, part))
        return out


def inner_leg_length(tr, part) -> dict[str, float]:
    """How far the stances between the first and the last exceed ``inner_leg_length_max`` (m;
    nothing where it is None)."""
    limit = part.settings.get("inner_leg_length_max")
    if limit is None:
        return {}
    excess = []
    for sl in part.slices[1:-1]:
        knots = np.arange(sl.start, sl.stop)
        feet = np.flatnonzero(tr.contact[sl.start])
        lengths = np.linalg.norm(tr.p[knots, None, :] - tr.foot_pos[knots][:, feet, :], axis=2)
        excess.append(positive_part(lengths - float(limit)))
    return {f"{part.tag}.inner_leg_length": max(excess, default=0.0)}
