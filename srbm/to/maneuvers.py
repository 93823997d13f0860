"""Maneuvers of paper §IV-D as segments: a mode sequence plus the constraints that shape it.

A maneuver is a list of segments (``run``, ``turn``, ``spin_jump``); a single maneuver is a
list of one, a composition (``sequence``) is several, each starting where the previous one
ended (position, heading, time and stance-foot alternation). Continuous quantities a sweep
varies (speed, angle, height, yaw) are NLP *parameters* named ``"<segment>.<name>"``, so one
compiled problem serves a whole library; structural ones (steps, knots) shape the problem.

Boundary constraints that fix the *start* of a segment are applied only to the first segment
of a maneuver: later segments inherit their start from continuity, and repeating those
equalities would make the constraint Jacobian rank deficient.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Optional

import casadi as ca
import numpy as np

from srbm.registry import Registry
from srbm.to import quaternion as quat
from srbm.to.transcription import FOOT_SIDE, Mode, RobotParams, Transcription

SEGMENTS: Registry[type] = Registry("maneuver kind")


@dataclass
class Frame:
    """Where a segment starts: heading (rad), time, CoM position and next stance foot."""

    heading: object = 0.0
    time: float = 0.0
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    next_foot: int = 0


@dataclass
class ModeGuess:
    X: np.ndarray          # (13, N)
    F: np.ndarray          # (3 * feet, N), units of body weight
    T: float
    P: np.ndarray          # (3 * feet,)


def deg(x):
    return x * (math.pi / 180.0)


def yaw_q_np(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def rot2(h: float) -> np.ndarray:
    return np.array([[math.cos(h), -math.sin(h)], [math.sin(h), math.cos(h)]])


class Segment:
    """Base class: subclasses declare ``parameters`` and implement the maneuver's parts."""

    parameters: tuple[str, ...] = ()

    def __init__(self, index: int, cfg: dict, robot: RobotParams, first_foot: int) -> None:
        self.index = index
        self.cfg = cfg
        self.robot = robot
        self.first_foot = first_foot
        unknown = set(cfg) - set(self.parameters) - set(self.options()) - {"kind"}
        if unknown:
            raise ValueError(f"{self.kind} has no setting {sorted(unknown)}; settings: "
                             f"{sorted(set(self.parameters) | set(self.options()))}")

    @property
    def kind(self) -> str:
        return self.kind_name

    @dataclass
    class Settings:
        pass

    @classmethod
    def options(cls) -> dict:
        """Settings other than the NLP parameters, with their defaults."""
        return {k: v for k, v in asdict(cls.Settings()).items() if k not in cls.parameters}

    def opt(self, name: str):
        return self.cfg.get(name, self.options()[name])

    def param_values(self) -> dict[str, float]:
        defaults = asdict(self.Settings())
        missing = [p for p in self.parameters if self.cfg.get(p, defaults.get(p)) is None]
        if missing:
            raise ValueError(f"{self.kind}: parameter(s) {missing} have no value")
        return {p: float(self.cfg.get(p, defaults[p])) for p in self.parameters}

    def settings(self) -> dict:
        """Every setting with defaults filled in (what the trajectory's meta records)."""
        out = asdict(self.Settings())
        out.update(self.cfg)
        return out

    # interface ------------------------------------------------------------------
    def modes(self) -> list[Mode]:
        raise NotImplementedError

    def headings(self, params, h0) -> list:
        raise NotImplementedError

    def end_heading(self, params, h0):
        raise NotImplementedError

    def constrain(self, nlp: Transcription, ms: range, params, h0, first: bool) -> None:
        raise NotImplementedError

    def guess(self, params: dict[str, float], start: Frame, knots: int) -> list[ModeGuess]:
        raise NotImplementedError

    def next_foot(self) -> int:
        return self.first_foot


# ---------------------------------------------------------------------- guess helpers
def _sample_modes(durations, feet_per_mode, knots, t0, sketch, robot, foot_spacing) -> list[ModeGuess]:
    """Turn a continuous sketch (p, v, a, yaw, yaw rate as functions of t) into knot guesses.

    Forces are what the sketch's acceleration needs, shared evenly by the stance feet;
    feet sit beside the CoM at mid-stance, ``foot_spacing`` from the heading line.
    """
    out, t = [], t0
    g = robot.gravity
    for duration, feet in zip(durations, feet_per_mode):
        ts = t + np.linspace(0.0, duration, knots)
        X = np.zeros((13, knots))
        F = np.zeros((3 * len(feet), knots))
        for k, tau in enumerate(ts):
            p, v, a, yaw, yaw_rate = sketch(tau)
            X[0:3, k], X[3:7, k], X[7:10, k] = p, yaw_q_np(yaw), v
            X[10:13, k] = (0.0, 0.0, yaw_rate)
            for s in range(len(feet)):
                F[3 * s:3 * s + 3, k] = (np.asarray(a) + np.array([0, 0, g])) / g / len(feet)
        p_mid, _, _, yaw_mid, _ = sketch(t + duration / 2)
        P = np.zeros(3 * len(feet))
        for s, foot in enumerate(feet):
            lateral = np.array([-math.sin(yaw_mid), math.cos(yaw_mid)])
            P[3 * s:3 * s + 2] = np.asarray(p_mid)[:2] + FOOT_SIDE[foot] * foot_spacing * lateral
        out.append(ModeGuess(X=X, F=F, T=float(duration), P=P))
        t += duration
    return out


def _alternating(first_foot: int, steps: int) -> list[str]:
    names = ("stance_left", "stance_right")
    return [names[(first_foot + i) % 2] for i in range(steps)]


def _heading_frame_velocity(v, h):
    """Forward and lateral components of a world-frame velocity for heading h."""
    return ca.cos(h) * v[0] + ca.sin(h) * v[1], -ca.sin(h) * v[0] + ca.cos(h) * v[1]


class SteppingSegment(Segment):
    """``steps`` alternating single stances (running and turning)."""

    def modes(self) -> list[Mode]:
        lo, hi = self.opt("stance_duration")
        return [Mode(n, (lo, hi), self.index) for n in _alternating(self.first_foot, int(self.opt("steps")))]

    def next_foot(self) -> int:
        return (self.first_foot + int(self.opt("steps"))) % 2

    def stepping_guess(self, step_duration: float, start: Frame, knots: int, sketch) -> list[ModeGuess]:
        modes = self.modes()
        return _sample_modes([step_duration] * len(modes), [m.feet for m in modes], knots, start.time, sketch,
                             self.robot, self.robot.delta_min + 0.04)


# ---------------------------------------------------------------------- running
@SEGMENTS.register("run")
class Run(SteppingSegment):
    """Grounded running: alternating single stances at an average speed along the heading."""

    kind_name = "run"
    parameters = ("speed",)

    @dataclass
    class Settings:
        speed: float = 2.0                  # average forward speed, m/s
        steps: int = 2                      # single stances per cycle
        stance_duration: list[float] = field(default_factory=lambda: [0.27, 0.5])  # s
        heading_tol_deg: float = 3.0        # θ_tol of q(i,1), q(F,N) from q_run
        mirror_tol_deg: float = 2.0         # θ_mirror
        periodic_velocity: bool = True      # v_x(m,N)=v_x(m,1), v_y mirrored (ours: loopable)

    def headings(self, params, h0) -> list:
        return [h0] * int(self.opt("steps"))

    def end_heading(self, params, h0):
        return h0

    def constrain(self, nlp, ms, params, h0, first) -> None:
        first_mv, last_mv = nlp.vars[ms[0]], nlp.vars[ms[-1]]
        N = nlp.knots - 1
        q_run = quat.yaw_quaternion(h0)
        tol = math.sin(deg(self.opt("heading_tol_deg")) / 2) ** 2
        if first:
            nlp.add_at_most(f"run[{self.index}].start_heading", quat.misalignment(first_mv.get("q", 0), q_run), tol)
        nlp.add_at_most(f"run[{self.index}].end_heading", quat.misalignment(last_mv.get("q", N), q_run), tol)
        # average velocity along the heading, zero average lateral velocity
        disp = last_mv.get("p", N) - first_mv.get("p", 0)
        fwd, lat = _heading_frame_velocity(disp, h0)
        nlp.add_equal(f"run[{self.index}].average_speed", fwd, params["speed"] * nlp.total_duration(ms))
        nlp.add_equal(f"run[{self.index}].average_lateral", lat, 0.0)
        mirror_tol = math.sin(deg(self.opt("mirror_tol_deg")) / 2) ** 2
        q_h_inv = quat.conjugate(q_run)
        for m in ms:
            mv = nlp.vars[m]
            a, b = mv.state(0), mv.state(N)
            rows = [b[2] - a[2], b[9] - a[9], b[11] - a[11],      # p_z, v_z, ω_y cyclic
                    b[10] + a[10], b[12] + a[12]]                  # ω_x, ω_z mirrored
            if self.opt("periodic_velocity"):
                fa, la = _heading_frame_velocity(a[7:10], h0)
                fb, lb = _heading_frame_velocity(b[7:10], h0)
                rows += [fb - fa, lb + la]
            nlp.add_equal(f"run[{self.index}].cyclic[{m}]", ca.vertcat(*rows))
            qa = quat.multiply(q_h_inv, mv.get("q", 0))
            qb = quat.multiply(q_h_inv, mv.get("q", N))
            nlp.add_at_most(f"run[{self.index}].mirror[{m}]", quat.misalignment(quat.sagittal_mirror(qb), qa), mirror_tol)

    def step_duration_guess(self, speed: float) -> float:
        lo, hi = self.opt("stance_duration")
        return float(np.clip(0.36 - 0.04 * speed, lo, hi))

    def guess(self, params, start, knots) -> list[ModeGuess]:
        speed, h0 = params["speed"], float(start.heading)
        z = self.robot.com_height - 0.03
        direction = np.array([math.cos(h0), math.sin(h0), 0.0])
        t0, p0 = start.time, np.array([start.position[0], start.position[1], z])

        def sketch(t):
            return p0 + speed * (t - t0) * direction, speed * direction, np.zeros(3), h0, 0.0

        return self.stepping_guess(self.step_duration_guess(speed), start, knots, sketch)


# ---------------------------------------------------------------------- turning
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
        stance_duration: list[float] = field(default_factory=lambda: [0.2, 0.5])  # s
        start_tol_deg: float = 3.0          # q(i,1) within this of the start heading
        turn_tol_deg: float = 3.0           # θ_turn of q(F,N) from q_turn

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
            tol0 = math.sin(deg(self.opt("start_tol_deg")) / 2) ** 2
            nlp.add_at_most(f"turn[{self.index}].start_heading",
                            quat.misalignment(first_mv.get("q", 0), quat.yaw_quaternion(h0)), tol0)
            v0 = first_mv.get("v", 0)
            nlp.add_equal(f"turn[{self.index}].start_velocity", v0[:2],
                          params["speed"] * ca.vertcat(ca.cos(h0), ca.sin(h0)))
        tol = math.sin(deg(self.opt("turn_tol_deg")) / 2) ** 2
        nlp.add_at_most(f"turn[{self.index}].end_heading",
                        quat.misalignment(last_mv.get("q", N), quat.yaw_quaternion(h_end)), tol)
        nlp.add_equal(f"turn[{self.index}].end_velocity", last_mv.get("v", N)[:2],
                      params["speed"] * ca.vertcat(ca.cos(h_end), ca.sin(h_end)))
        nlp.add_equal(f"turn[{self.index}].height", last_mv.get("p", N)[2] - first_mv.get("p", 0)[2])

    def guess(self, params, start, knots) -> list[ModeGuess]:
        speed, h0 = params["speed"], float(start.heading)
        angle = deg(params["angle"])
        modes = self.modes()
        lo, hi = self.opt("stance_duration")
        duration = float(np.clip(0.34 - 0.03 * speed, lo, hi))
        total = duration * len(modes)
        rate = angle / total
        z = self.robot.com_height - 0.03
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


# ---------------------------------------------------------------------- spin jump
@SEGMENTS.register("spin_jump")
class SpinJump(Segment):
    """Double stance -> flight -> flight -> double stance; apex ``height``, turn ``yaw``."""

    kind_name = "spin_jump"
    parameters = ("height", "yaw")

    @dataclass
    class Settings:
        height: float = 1.2                 # CoM apex height p_z(2,N), m
        yaw: float = -90.0                  # heading change, deg
        displacement: list[float] = field(default_factory=lambda: [0.0, 0.0])  # m, in the start heading frame
        liftoff_duration: list[float] = field(default_factory=lambda: [0.2, 1.2])   # s
        flight_duration: list[float] = field(default_factory=lambda: [0.05, 1.0])   # s, each flight
        touchdown_duration: list[float] = field(default_factory=lambda: [0.2, 1.2]) # s
        liftoff_tol_deg: float = 10.0       # θ_liftoff of q(i,N)
        touchdown_loose_tol_deg: float = 30.0  # θ_touchdown_i of q(F,1)
        touchdown_tol_deg: float = 2.0      # θ_touchdown_F of q(F,N)
        stand_height: Optional[float] = None  # start/end CoM height, m (None: robot.com_height)

    def stand_height(self) -> float:
        h = self.opt("stand_height")
        return float(self.robot.com_height if h is None else h)

    def modes(self) -> list[Mode]:
        return [Mode("double_stance", tuple(self.opt("liftoff_duration")), self.index),
                Mode("flight", tuple(self.opt("flight_duration")), self.index),
                Mode("flight", tuple(self.opt("flight_duration")), self.index),
                Mode("double_stance", tuple(self.opt("touchdown_duration")), self.index)]

    def headings(self, params, h0) -> list:
        h1 = self.end_heading(params, h0)
        return [h0, h0, h1, h1]

    def end_heading(self, params, h0):
        return h0 + deg(params["yaw"])

    def constrain(self, nlp, ms, params, h0, first) -> None:
        lift, up, down, land = (nlp.vars[m] for m in ms)
        N = nlp.knots - 1
        h1 = self.end_heading(params, h0)
        q0, q1 = quat.yaw_quaternion(h0), quat.yaw_quaternion(h1)
        z_stand = self.stand_height()
        tag = f"spin_jump[{self.index}]"
        if first:
            nlp.add_equal(f"{tag}.start_at_rest", ca.vertcat(lift.get("v", 0), lift.get("w", 0)))
            nlp.add_equal(f"{tag}.start_height", lift.get("p", 0)[2], z_stand)
            nlp.add_equal(f"{tag}.start_orientation", quat.multiply(quat.conjugate(q0), lift.get("q", 0))[1:])
        nlp.add_at_most(f"{tag}.liftoff_orientation", quat.misalignment(lift.get("q", N), q0),
                        math.sin(deg(self.opt("liftoff_tol_deg")) / 2) ** 2)
        nlp.add_equal(f"{tag}.apex", ca.vertcat(up.get("p", N)[2] - params["height"], up.get("v", N)[2]))
        nlp.add_at_most(f"{tag}.touchdown_orientation", quat.misalignment(land.get("q", 0), q1),
                        math.sin(deg(self.opt("touchdown_loose_tol_deg")) / 2) ** 2)
        nlp.add_at_most(f"{tag}.final_orientation", quat.misalignment(land.get("q", N), q1),
                        math.sin(deg(self.opt("touchdown_tol_deg")) / 2) ** 2)
        nlp.add_equal(f"{tag}.end_at_rest", ca.vertcat(land.get("v", N), land.get("w", N)))
        nlp.add_equal(f"{tag}.end_height", land.get("p", N)[2], z_stand)
        dx, dy = (float(d) for d in self.opt("displacement"))
        disp = land.get("p", N)[:2] - lift.get("p", 0)[:2]
        target = ca.vertcat(ca.cos(h0) * dx - ca.sin(h0) * dy, ca.sin(h0) * dx + ca.cos(h0) * dy)
        nlp.add_equal(f"{tag}.displacement", disp, target)

    def guess(self, params, start, knots) -> list[ModeGuess]:
        g = self.robot.gravity
        height, h0 = params["height"], float(start.heading)
        yaw = deg(params["yaw"])
        z_s = self.stand_height()
        crouch = 0.08
        z_lo = z_s + crouch
        rise = max(height - z_lo, 0.02)
        v0 = math.sqrt(2 * g * rise)
        t_push = 2 * crouch / v0
        t_up = v0 / g
        t_down = t_up
        t_land = t_push
        dx, dy = (float(d) for d in self.opt("displacement"))
        disp = np.r_[rot2(h0) @ np.array([dx, dy]), 0.0]
        t0 = start.time
        base = np.array([start.position[0], start.position[1], z_s])
        t_a, t_c = t0 + t_push, t0 + t_push + t_up + t_down
        flight = t_up + t_down
        a_push = v0 / t_push

        def sketch(t):
            if t <= t_a:
                s = t - t0
                return base + [0, 0, 0.5 * a_push * s * s], np.array([0, 0, a_push * s]), np.array([0, 0, a_push]), h0, 0.0
            if t <= t_c:
                s = t - t_a
                frac = s / flight
                p = base + disp * frac + [0, 0, crouch + v0 * s - 0.5 * g * s * s]
                v = disp / flight + [0, 0, v0 - g * s]
                return p, v, np.array([0, 0, -g]), h0 + yaw * frac, yaw / flight
            s = min(t - t_c, t_land)
            vz = -v0 + a_push * s
            p = base + disp + [0, 0, crouch - v0 * s + 0.5 * a_push * s * s]
            return p, np.array([0, 0, vz]), np.array([0, 0, a_push]), h0 + yaw, 0.0

        modes = self.modes()
        return _sample_modes([t_push, t_up, t_down, t_land], [m.feet for m in modes], knots, t0,
                             sketch, self.robot, 0.13)


# ---------------------------------------------------------------------- composition
@dataclass
class CompiledManeuver:
    """The segments of a maneuver with the mode table and heading schedule they produce."""

    name: str
    segments: list[Segment]
    modes: list[Mode]
    mode_ranges: list[range]
    parameter_names: list[str]

    def parameter_values(self) -> dict[str, float]:
        out = {}
        for seg in self.segments:
            out.update({f"{seg.index}.{k}": v for k, v in seg.param_values().items()})
        return out

    def segment_params(self, seg: Segment, source: dict) -> dict:
        return {p: source[f"{seg.index}.{p}"] for p in seg.parameters}

    def headings(self, source: dict) -> tuple[list, list]:
        """Per-mode nominal headings and per-segment start headings (floats or SX)."""
        per_mode, starts, h = [], [], 0.0
        for seg in self.segments:
            starts.append(h)
            params = self.segment_params(seg, source)
            per_mode += seg.headings(params, h)
            h = seg.end_heading(params, h)
        return per_mode, starts


def compile_maneuver(name: str, segments_cfg: list[dict], robot: RobotParams) -> CompiledManeuver:
    if not segments_cfg:
        raise ValueError(f"maneuver {name!r} has no segments")
    segments, modes, ranges, foot = [], [], [], 0
    for i, cfg in enumerate(segments_cfg):
        cfg = dict(cfg)
        kind = cfg.get("kind")
        seg = SEGMENTS.get(kind)(i, cfg, robot, foot)
        seg_modes = seg.modes()
        ranges.append(range(len(modes), len(modes) + len(seg_modes)))
        modes += seg_modes
        foot = seg.next_foot()
        segments.append(seg)
    names = [f"{s.index}.{p}" for s in segments for p in s.parameters]
    return CompiledManeuver(name, segments, modes, ranges, names)
