"""Dynamic turning (paper §IV-D2): the heading turned by ``angle`` over ``steps`` single stances."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import casadi as ca
import numpy as np

from srbm.to import quaternion as quat
from srbm.to.maneuvers.base import SEGMENTS, ModeGuess, SteppingSegment, deg, tolerance


@SEGMENTS.register("turn")
class Turn(SteppingSegment):
    """A turn of ``angle`` degrees over ``steps`` single stances at ``speed``."""

    kind_name = "turn"
    parameters = ("speed", "angle")

    @dataclass
    class Settings:
        speed: float = 2.0                  # speed at the first and last knot, m/s
        angle: float = 90.0                 # total heading change, deg (+ = left)
        steps: int = 4                      # single stances
        # s; replaced per entry by a library's library.durations (conf/library/turn_speeds.yaml)
        stance_duration: list[float] = field(default_factory=lambda: [0.2, 0.5])
        start_tol_deg: float = 3.0          # q(i,1) within this of the start heading
        turn_tol_deg: float = 3.0           # θ_turn of q(F,N) from q_turn
        # Ours, beyond the paper: min_height ≤ p_z ≤ max_height at every knot of the turn (m;
        # None = that side off, the schema's default: the paper's turn). The paper asks only
        # p_z(F,N) = p_z(1,1), and ∫|F|² rewards short legs, so the turn crouches at its ends.
        # The band is the robot's (conf/robot/<name>.yaml `limits: turn_min_height,
        # turn_max_height`, with its measurements); conf/maneuver/turn.yaml and the segments of
        # conf/maneuver/turn_then_turn.yaml read it from there.
        min_height: Optional[float] = None
        max_height: Optional[float] = None

    def headings(self, params, h0) -> list:
        steps = int(self.opt("steps"))
        return [h0 + deg(params["angle"]) * (i + 0.5) / steps for i in range(steps)]

    def end_heading(self, params, h0):
        return h0 + deg(params["angle"])

    def constrain(self, nlp, ms, params, h0, first) -> None:
        first_mv, last_mv = nlp.vars[ms[0]], nlp.vars[ms[-1]]
        N = nlp.knots - 1
        h_end = self.end_heading(params, h0)
        if first:
            nlp.add_at_most(f"turn[{self.index}].start_heading",
                            quat.misalignment(first_mv.get("q", 0), quat.yaw_quaternion(h0)),
                            tolerance(self.opt("start_tol_deg")))
            v0 = first_mv.get("v", 0)
            nlp.add_equal(f"turn[{self.index}].start_velocity", v0[:2],
                          params["speed"] * ca.vertcat(ca.cos(h0), ca.sin(h0)))
        nlp.add_at_most(f"turn[{self.index}].end_heading",
                        quat.misalignment(last_mv.get("q", N), quat.yaw_quaternion(h_end)),
                        tolerance(self.opt("turn_tol_deg")))
        nlp.add_equal(f"turn[{self.index}].end_velocity", last_mv.get("v", N)[:2],
                      params["speed"] * ca.vertcat(ca.cos(h_end), ca.sin(h_end)))
        nlp.add_equal(f"turn[{self.index}].height", last_mv.get("p", N)[2] - first_mv.get("p", 0)[2])
        self.constrain_height_band(nlp, ms)

    def constrain_height_band(self, nlp, ms) -> None:
        """Ours: min_height <= p_z <= max_height at every knot of the segment, where set."""
        z = ca.vertcat(*[nlp.vars[m].get("p", k)[2] for m in ms for k in range(nlp.knots)])
        tag = f"{self.kind}[{self.index}]"
        if self.opt("min_height") is not None:
            nlp.add_at_least(f"{tag}.min_height", z, float(self.opt("min_height")))
        if self.opt("max_height") is not None:
            nlp.add_at_most(f"{tag}.max_height", z, float(self.opt("max_height")))

    def guess_height(self, params) -> float:
        """The guess's CoM height, m: a little below standing, inside the band."""
        lo_z, hi_z = self.opt("min_height"), self.opt("max_height")
        return float(np.clip(self.robot.com_height - 0.03, -np.inf if lo_z is None else lo_z,
                             np.inf if hi_z is None else hi_z))

    def guess(self, params, start, knots) -> list[ModeGuess]:
        speed, h0 = params["speed"], float(start.heading)
        angle = deg(params["angle"])
        modes = self.modes()
        lo, hi = self.opt("stance_duration")
        duration = float(np.clip(0.34 - 0.03 * speed, lo, hi))
        total = duration * len(modes)
        rate = angle / total
        z = self.guess_height(params)
        t0, p0 = start.time, np.array([start.position[0], start.position[1], z])

        def sketch(t):
            s = t - t0
            yaw = h0 + rate * s
            if abs(rate) < 1e-9:
                xy = speed * s * np.array([math.cos(h0), math.sin(h0)])
            else:
                xy = speed / rate * np.array([math.sin(yaw) - math.sin(h0), math.cos(h0) - math.cos(yaw)])
            v = speed * np.array([math.cos(yaw), math.sin(yaw), 0.0])
            a = speed * rate * np.array([-math.sin(yaw), math.cos(yaw), 0.0])
            return p0 + np.array([xy[0], xy[1], 0.0]), v, a, yaw, rate

        return self.stepping_guess(duration, start, knots, sketch)
