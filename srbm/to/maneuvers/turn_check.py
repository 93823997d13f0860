"""Independent re-check of ``turn`` (paper §IV-D2), in NumPy."""

from __future__ import annotations

import math

import numpy as np

from srbm import rotations
from srbm.to.maneuvers.checking import MANEUVER_CHECKS, ManeuverCheck, abs_max, positive_part, tolerance


@MANEUVER_CHECKS.register("turn")
class TurnCheck(ManeuverCheck):
    @staticmethod
    def mode_count(settings) -> int:
        return int(settings["steps"])

    @staticmethod
    def end_heading(settings, h0) -> float:
        return h0 + math.radians(settings["angle"])

    @staticmethod
    def check(tr, part) -> dict[str, float]:
        seg, h0, tag = part.settings, part.heading, part.tag
        first, last = part.first_knot, part.last_knot
        h1 = TurnCheck.end_heading(seg, h0)
        out = {}
        if part.first:
            out[f"{tag}.start_heading"] = positive_part(
                rotations.misalignment(tr.q[first], rotations.from_yaw(h0)) - tolerance(seg["start_tol_deg"]))
            out[f"{tag}.start_velocity"] = abs_max(tr.v[first, :2] - seg["speed"] * np.array([math.cos(h0), math.sin(h0)]))
        out[f"{tag}.end_heading"] = positive_part(
            rotations.misalignment(tr.q[last], rotations.from_yaw(h1)) - tolerance(seg["turn_tol_deg"]))
        out[f"{tag}.end_velocity"] = abs_max(tr.v[last, :2] - seg["speed"] * np.array([math.cos(h1), math.sin(h1)]))
        out[f"{tag}.height"] = abs(tr.p[last, 2] - tr.p[first, 2])
        out.update(height_band(tr, part))
        return out


def height_band(tr, part) -> dict[str, float]:
    """Ours: the CoM within [min_height, max_height] at every knot of the segment, where set."""
    seg, tag = part.settings, part.tag
    z = tr.p[part.first_knot:part.last_knot + 1, 2]
    out = {}
    if seg.get("min_height") is not None:
        out[f"{tag}.min_height"] = positive_part(seg["min_height"] - z)
    if seg.get("max_height") is not None:
        out[f"{tag}.max_height"] = positive_part(z - seg["max_height"])
    return out
