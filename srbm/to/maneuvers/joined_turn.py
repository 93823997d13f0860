"""A turn that joins the running gait (ours, issue 24): it starts and ends in the running state.

The paper's turn (§IV-D2, :mod:`.turn`) fixes only the heading and the horizontal speed at its
ends; its height, pitch, angular velocity and feet are free, so it cannot be spliced into a
running reference. A joined turn takes the running cycle's state at a touch-down of its ``lead``
foot at the same speed (:class:`srbm.gait_join.GaitJoin`: NLP parameters ``join_*`` given at
solve time from the running library) and makes both ends that state:

* first knot: CoM height, orientation, velocity and angular velocity of the running cycle at the
  lead foot's touch-down, at the start heading h0; the first stance (the lead foot's) where
  running places it;
* last knot: the same state turned to h1 = h0 + angle (velocity and orientation turned, the
  body-frame angular velocity as it is); the last stance (the other foot's) lifting off where
  running lifts it off, the lead foot landing where running lands it;
* the last stance is a running step: the body's yaw at its touch-down is h1 plus the running
  cycle's yaw at that foot's touch-down, so the foot that lifts off at the end stands as running
  leaves it. Without it (measured, 1.0 m/s, 4 steps) the body turned 19 deg over that foot and
  the full-body joints at the join differed from running's by 0.33 rad (the hip yaw); with it by
  0.017 rad, the running cycle's own loop closure, for 0.5 % more cost.

The footstep constraint's nominal headings go from h0 in the first stance to h1 in the last
(h0 + angle·i/(steps-1)): both end stances are running's, placed about its heading. Under the
turn's mid-step headings (h0 + angle·(i+½)/steps) running's own first foothold lies only
0.02-0.06 m beside the CoM line (4 steps, 0.5-2.0 m/s), inside δ_min = 0.08 m. The paper's turn's
CoM band (ours) is kept as an option: its upper side, 0.92 m, lies below running height at
0.1-2.0 m/s, so conf/maneuver/joined_turn.yaml keeps only the lower side.

Steps are even, from the lead foot's stance to the other foot's, so running resumes at the lead
foot's next touch-down, at the phase it left. The swing feet's ground points just outside the
turn (the trail foot's lift-off, the lead foot's landing) are recorded as ``meta["footholds"]``;
the swing references and the retargeting start and end there.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import casadi as ca

from srbm import rotations
from srbm.gait_join import FEET, PARAMETERS
from srbm.to import quaternion as quat
from srbm.to.maneuvers.base import SEGMENTS, deg
from srbm.to.maneuvers.turn import Turn
from srbm.to.transcription import FOOT_NAMES


def _turned(h, xy):
    """A heading-frame ground vector (x, y) in the world frame of heading h (symbolic or float)."""
    return ca.vertcat(ca.cos(h) * xy[0] - ca.sin(h) * xy[1], ca.sin(h) * xy[0] + ca.cos(h) * xy[1])


class _Join:
    """The join's NLP parameters by field (srbm.gait_join's table); ``prefix`` selects a second
    join's (``end_``: the state a speed change ends in, srbm/to/maneuvers/joined_speed_change.py)."""

    def __init__(self, params, prefix: str = "") -> None:
        x = [params[prefix + name] for name in PARAMETERS]
        self.z, self.q, self.v, self.w = x[0], ca.vertcat(*x[1:5]), ca.vertcat(*x[5:8]), ca.vertcat(*x[8:11])
        self.lead, self.trail, self.trail_yaw = ca.vertcat(*x[11:13]), ca.vertcat(*x[13:15]), x[15]


@SEGMENTS.register("joined_turn")
class JoinedTurn(Turn):
    """A turn of ``angle`` degrees over ``steps`` single stances from and back into running at ``speed``."""

    kind_name = "joined_turn"
    parameters = ("speed", "angle")
    boundary_parameters = PARAMETERS
    end_parameter_prefix = ""               # the end join's parameters: the start's (turned)

    @dataclass
    class Settings:
        speed: float = 2.0                  # the running speed it joins, m/s (the running library's state there)
        angle: float = 90.0                 # total heading change, deg (+ = left)
        # single stances, even: the lead foot's first, the other's last. 6, not the paper's 4: with
        # both ends running's only the middle stances turn the velocity; measured, a 4-step 90° turn
        # is feasible for Cassie at 0.1-2.1 m/s (+90°, left lead), over the knee / hip-pitch torque
        # at 2.2-2.3 (1.01x, 1.08x) and without a solution from 2.4 m/s on
        steps: int = 6
        # the foot whose touch-down the turn starts at and lands at its end: left = the running
        # cycle's phase 0, right = phase 0.5 (srbm.gait_join)
        lead: str = "left"
        # s; replaced per entry by a library's library.durations (conf/library/joined_turn_speeds.yaml)
        stance_duration: list[float] = field(default_factory=lambda: [0.2, 0.5])
        min_height: Optional[float] = None  # m, p_z at every knot (ours, as Turn's); None: off
        max_height: Optional[float] = None
        # m, CoM-to-stance-foot in the stances between the first and the last (whose ends are
        # running's); None: only the leg_length term's L_max. A slow turn of many steps has the same
        # need as a speed change (JoinedSpeedChange.Settings): measured, 10 steps within mu = 0.3 at
        # 0.5 m/s begin a middle stance at full reach, the retargeted CoM 5.6 mm off (tolerance 5 mm)
        inner_leg_length_max: Optional[float] = None

    def __init__(self, index, cfg, robot, first_foot) -> None:
        name = cfg.get("lead", self.Settings.lead)
        if name not in FEET:
            raise ValueError(f"joined_turn: lead={name!r} must be one of {sorted(FEET)}")
        self.lead = FEET[name]
        # a maneuver's first segment starts on the lead foot; a later one must be handed it
        super().__init__(index, cfg, robot, self.lead if index == 0 else first_foot)
        if self.first_foot != self.lead:
            raise ValueError(f"joined_turn leads with the {name} foot, but follows a segment that hands over "
                             f"to the {FOOT_NAMES[first_foot]} one")
        steps = int(self.opt("steps"))
        if steps < 2 or steps % 2:
            raise ValueError(f"joined_turn: steps={steps} must be even (>= 2): the turn starts at the lead "
                             "foot's touch-down and hands back to running at its next one")

    @staticmethod
    def joined_speeds(settings) -> dict[str, float]:
        """The running speed of each join (by its parameters' prefix): a turn starts and ends in one."""
        return {"": float(settings["speed"])}

    def headings(self, params, h0) -> list:
        steps = int(self.opt("steps"))
        return [h0 + deg(params["angle"]) * i / (steps - 1) for i in range(steps)]

    def constrain(self, nlp, ms, params, h0, first) -> None:
        first_mv, last_mv = nlp.vars[ms[0]], nlp.vars[ms[-1]]
        N = nlp.knots - 1
        h1 = self.end_heading(params, h0)
        start, end = _Join(params), _Join(params, self.end_parameter_prefix)
        tag = f"{self.kind}[{self.index}]"
        if first:   # the lead foot's stance first, placed as running places it
            self._join_state(nlp, f"{tag}.start", first_mv, 0, start, h0)
            nlp.add_equal(f"{tag}.start_foot", first_mv.foot(0)[:2] - first_mv.get("p", 0)[:2], _turned(h0, start.lead))
        self._join_state(nlp, f"{tag}.end", last_mv, N, end, h1)
        # the trail foot's stance last, lifting off where running lifts it off
        nlp.add_equal(f"{tag}.end_foot", last_mv.foot(0)[:2] - last_mv.get("p", N)[:2], _turned(h1, end.trail))
        # the last stance is a running step: at its touch-down the body's x axis points along
        # h1 + trail_yaw (its ground projection has no component across that direction)
        axis = quat.rotation_matrix(last_mv.get("q", 0))[:2, 0]
        h_td = h1 + end.trail_yaw
        nlp.add_equal(f"{tag}.last_touchdown_yaw", -ca.sin(h_td) * axis[0] + ca.cos(h_td) * axis[1])
        self.constrain_height_band(nlp, ms)
        self.constrain_inner_leg_length(nlp, ms)

    def constrain_inner_leg_length(self, nlp, ms) -> None:
        """|p - foot| <= inner_leg_length_max at every knot of the stances between the first and
        the last (none where it is None)."""
        limit = self.opt("inner_leg_length_max")
        if limit is None:
            return
        lengths = [ca.sumsqr(nlp.vars[m].get("p", k) - nlp.vars[m].foot(0)) for m in ms[1:-1] for k in range(nlp.knots)]
        if lengths:
            nlp.add_at_most(f"{self.kind}[{self.index}].inner_leg_length", ca.vertcat(*lengths), float(limit) ** 2)

    @staticmethod
    def _join_state(nlp, name, mv, k, join: _Join, h) -> None:
        """Knot k of mode ``mv`` in the join's state at heading h (10 equalities; the orientation
        by the vector part of q_ref* ⊗ q, its scalar part follows from the unit norm)."""
        q_ref = quat.multiply(quat.yaw_quaternion(h), join.q)
        nlp.add_equal(f"{name}_height", mv.get("p", k)[2], join.z)
        nlp.add_equal(f"{name}_orientation", quat.multiply(quat.conjugate(q_ref), mv.get("q", k))[1:4])
        nlp.add_equal(f"{name}_velocity", mv.get("v", k), ca.vertcat(_turned(h, join.v[:2]), join.v[2]))
        nlp.add_equal(f"{name}_angular_velocity", mv.get("w", k), join.w)

    def guess_height(self, params) -> float:
        return float(params["join_z"])

    def footholds_before(self, params, h0, p_first) -> list:
        # the trail foot lifts off at the first knot from its running stance
        xy = rotations.planar(float(h0)) @ [params["join_trail_x"], params["join_trail_y"]]
        out = [None, None]
        out[1 - self.lead] = [p_first[0] + xy[0], p_first[1] + xy[1], 0.0]
        return out

    def footholds_after(self, params, h0, p_last) -> list:
        # the lead foot lands at the last knot where running's next stance of it is
        p = self.end_parameter_prefix
        xy = rotations.planar(float(self.end_heading(params, h0))) @ [params[p + "join_lead_x"], params[p + "join_lead_y"]]
        out = [None, None]
        out[self.lead] = [p_last[0] + xy[0], p_last[1] + xy[1], 0.0]
        return out
