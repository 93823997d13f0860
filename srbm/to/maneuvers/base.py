"""What every maneuver kind shares: the Segment interface, its start Frame and knot guesses.

A kind subclasses :class:`Segment` in its own module of this package, registers itself in
``SEGMENTS`` and declares its settings as a dataclass (the Hydra schema of its YAML). Its
independent NumPy re-check lives beside it in ``<kind>_check.py`` (see :mod:`.checking`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import casadi as ca
import numpy as np

from srbm import rotations
from srbm.registry import Registry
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


def tolerance(deg_value: float) -> float:
    """sin²(θ/2): the misalignment bound of an angle tolerance given in degrees."""
    return math.sin(deg(deg_value) / 2) ** 2


class Segment:
    """Base class: subclasses declare ``parameters`` and implement the maneuver's parts."""

    parameters: tuple[str, ...] = ()
    # NLP parameters whose values come at solve time, not from the config: the state of another
    # gait that the segment joins (a joined turn's running state, srbm.gait_join.PARAMETERS)
    boundary_parameters: tuple[str, ...] = ()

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

    def duration_bounds(self, params: dict[str, float], bounds: list[tuple[float, float]]) -> list[tuple[float, float]]:
        """Its modes' (min, max) durations at the parameter values ``params`` (numbers): ``bounds``,
        the config's, unless a kind sets them from its parameters (a speed change's cadence)."""
        return bounds

    def footholds_before(self, params: dict[str, float], h0: float, p_first) -> list:
        """[left, right]: the ground point ((3,), world frame) where a foot in the air at the
        segment's first knot lifted off, given the CoM there; None where unknown (here: both)."""
        return [None, None]

    def footholds_after(self, params: dict[str, float], h0: float, p_last) -> list:
        """[left, right]: where a foot in the air at the segment's last knot will land; None: unknown."""
        return [None, None]


# ---------------------------------------------------------------------- guess helpers
def sample_modes(durations, feet_per_mode, knots, t0, sketch, robot, foot_spacing) -> list[ModeGuess]:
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
            X[0:3, k], X[3:7, k], X[7:10, k] = p, rotations.from_yaw(yaw), v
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


def heading_frame_velocity(v, h):
    """Forward and lateral components of a world-frame (symbolic) vector for heading h."""
    return ca.cos(h) * v[0] + ca.sin(h) * v[1], -ca.sin(h) * v[0] + ca.cos(h) * v[1]


def alternating(first_foot: int, steps: int) -> list[str]:
    names = ("stance_left", "stance_right")
    return [names[(first_foot + i) % 2] for i in range(steps)]


class SteppingSegment(Segment):
    """``steps`` alternating single stances (running and turning)."""

    def modes(self) -> list[Mode]:
        lo, hi = self.opt("stance_duration")
        return [Mode(n, (lo, hi), self.index) for n in alternating(self.first_foot, int(self.opt("steps")))]

    def next_foot(self) -> int:
        return (self.first_foot + int(self.opt("steps"))) % 2

    def stepping_guess(self, step_duration: float, start: Frame, knots: int, sketch) -> list[ModeGuess]:
        modes = self.modes()
        return sample_modes([step_duration] * len(modes), [m.feet for m in modes], knots, start.time, sketch,
                            self.robot, self.robot.delta_min + 0.04)


class StandsAtRest:
    """Mixin of the jumps: they start and end standing at ``stand_height`` (None: the robot's)."""

    def stand_height(self) -> float:
        h = self.opt("stand_height")
        return float(self.robot.com_height if h is None else h)
