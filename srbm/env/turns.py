"""Turn commands (issue 24): the reference spliced running -> joined turn -> running in the new heading.

A turn is requested by an event term (mode ``interval``, like the speed commands of
:mod:`srbm.env.commands`):

* ``turn``          at episode time ``time`` turn by ``angle`` degrees (+ left);
* ``random_turns``  at an episode's first step, with probability ``probability``, plan ``count``
  turns ([lo, hi], drawn uniformly) at times uniform in ``window`` s, each to a direction drawn
  from ``angles``;
* ``command_mix``   issue 24's training mix per episode: turns (as ``random_turns``) with
  probability ``turn_fraction``, else one speed step with probability ``step_fraction``, else
  plain running (conf/randomization/turns.yaml).

The turn itself is an entry of a joined-turn library (``env.turns.libraries``: a name -> library
directory, the angle the library's own; ``left``: ``joined_turn_speeds`` +90°, ``right``:
``joined_turn_right_speeds`` -90°): a 6-step
turn whose first knot is the running reference's state at a touch-down of its *lead* foot (its
first stance: left for +90°, at running phase 0; right for -90°, at the running cycle's right
touch-down, phase 0.5) and whose last knot is that state turned by the angle. At a request the
environment (:meth:`srbm.env.locomotion_env.LocomotionEnv.request_turn`) schedules two segments:

1. running continues until the lead foot's next touch-down (the running phase the turn starts
   at); there the turn begins, placed and rotated so that its first knot lies on the running
   reference (same heading frame, CoM at the running CoM);
2. when the turn ends (3 running periods later: its stances take the running cadence), running
   resumes at the same phase, rotated by the angle and placed at the turn's last knot.

Choices: the turn is the library's knot-wise blend of the two entries around the robot's
reference speed (:meth:`srbm.library.Library.interpolate`; both running and turn entries are
blended linearly, so the blended turn starts in the blended running state); a robot whose speed
is outside the turn library's range, or that is already turning (from the request to the end of
the turn), has the request **refused** (counted in :attr:`TurnCommands.refused`); speed commands
are **frozen** while a robot turns (a speed request then is kept and followed after the turn).

**Without the turn reference** (``env.turns.reference=heading``, issue 24's ablation): no turn
library is read. At the lead foot's next touch-down the running reference itself is turned by the
angle about its CoM there (same phase, same speed, CoM continuous), and with it the heading frame
and the path: every heading-frame reward jumps to the new heading at once, so a reward knows only
the commanded heading. As with a joined turn, the command itself (the target heading, which the
``heading_command`` observation and the ``commanded_heading`` reward read) changes at the request,
up to one running period before the touch-down. The robot counts as turning (speed commands wait, the
turn's clock runs 0 -> 1) for ``env.turns.periods`` running periods from there, the joined
turns' length; ``env.turns.speed_range`` limits the speeds a turn is accepted at.

Each robot carries a *heading frame*, the yaw ``heading`` of its reference's placement: 0 until
its first turn, swept with the turn reference's own yaw during a turn, the old heading + angle
after. The reference path (:mod:`srbm.env.path`) follows it, the command is the *target heading*
(the path's heading after the last requested turn), and the heading-frame observation terms and
reward terms read it (:mod:`srbm.env.observations`, :mod:`srbm.env.rewards`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from srbm import rotations as quat
from srbm.env.events import EVENT_TERMS, step_length
from srbm.errors import ConfigError


@dataclass
class Segment:
    """A reference placed in the world from episode time ``start`` on: its time is ``t0 + t``
    (``t`` the episode time), world = Rz(yaw) local + offset; its gait phase is
    ``(phase0 + cycles * own phase) mod 1``; ``angle`` (rad) is a turn's, 0 for running."""

    ref: Any
    start: float
    t0: float
    yaw: float
    offset: np.ndarray
    phase0: float = 0.0
    cycles: float = 1.0
    angle: float = 0.0
    yaw0_local: float = 0.0                 # a turn's own yaw at its first knot
    path: np.ndarray | None = None          # running: the path it travels (x0, y0, heading)
    path_rel: np.ndarray | None = None      # turn: the path's origin minus the CoM at its start (xy)
    path_heading0: float = 0.0              # turn: the path's heading at its start
    heading_only: bool = False              # a turn without a turn reference (env.turns.reference=heading)
    duration: float = 0.0                   # heading-only turn: how long it counts as a turn (s)
    speed_change: bool = False              # a joined speed change (srbm.env.speed_changes)

    @property
    def spliced(self) -> bool:
        """A turn or a speed change: a reference of its own, its phase mapped onto running's."""
        return self.angle != 0.0 or self.speed_change


def place(ref_out: dict[str, np.ndarray], yaw: np.ndarray, offset: np.ndarray) -> dict[str, np.ndarray]:
    """The reference outputs (N, ...) rotated by ``yaw`` (N,) about z and shifted by ``offset``
    (N, 3): positions and world vectors rotated, orientations pre-multiplied, body-frame
    quantities (``w``, ``angular_momentum``) as they are."""
    out = dict(ref_out)
    per_foot = np.asarray(yaw)[:, None]
    out["p"] = quat.rotate_z(out["p"], yaw) + offset
    out["v"] = quat.rotate_z(out["v"], yaw)
    out["foot_pos"] = quat.rotate_z(out["foot_pos"], per_foot) + offset[:, None, :]
    out["foot_force"] = quat.rotate_z(out["foot_force"], per_foot)
    out["q"] = quat.mul(quat.from_yaw(yaw), out["q"])
    return out


def rotate_xy(yaw: float, xy) -> np.ndarray:
    return quat.planar(float(yaw)) @ np.asarray(xy, float)[:2]


TURN_REFERENCES = ("joined", "heading")       # env.turns.reference


def lead_mode(angle: float) -> str:
    """The mode a turn by ``angle`` degrees starts in: the stance on the inner foot (left for +)."""
    return "stance_left" if angle > 0 else "stance_right"


def lead_phase(run_ref, turn_traj=None, first: str | None = None) -> float:
    """The running phase at which a turn starts: the touch-down of the foot of the turn's first
    stance (``turn_traj``'s first mode, or the mode ``first``)."""
    first = str(turn_traj.modes[0]) if first is None else first
    traj = run_ref.traj
    for k, sl in enumerate(traj.mode_slices()):
        if str(traj.modes[k]) == first:
            return float((traj.t[sl.start] - traj.t[0]) / run_ref.period)
    raise ConfigError(f"a turn starting in {first} cannot join a running cycle of modes {list(traj.modes)}")


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


class TurnLibraries:
    """The joined-turn libraries of ``env.turns.libraries``: a name (a label: ``left``, ``right``)
    -> library directory, loaded on first use. A library's angle is its own heading change (its
    first entry's, to the degree), so a name never has to spell a signed number (Hydra's
    override grammar has no key ``-90``: ``env.turns.libraries.right=DIR`` replaces one,
    ``~env.turns.libraries.right`` drops it). A numeric name (runs saved before the names) states
    the angle, and its library is checked against it when loaded."""

    def __init__(self, libraries: Mapping[str, str] | None) -> None:
        self.paths = {str(k): str(v) for k, v in dict(libraries or {}).items()}
        self._libs: dict[str, Any] = {}
        self._angles: dict[str, float] = {n: float(n) for n in self.paths if _is_number(n)}
        self._refs: dict[tuple[float, float], Any] = {}

    @property
    def angles(self) -> list[float]:
        by_angle: dict[float, str] = {}
        for name in self.paths:
            angle = self._angle(name)
            if angle in by_angle:
                raise ConfigError(f"env.turns.libraries: {by_angle[angle]} and {name} both turn {angle:g} deg")
            by_angle[angle] = name
        return sorted(by_angle)

    def _angle(self, name: str) -> float:
        if name not in self._angles:
            self._angles[name] = float(round(self._turned_deg(self._load(name))))
        return self._angles[name]

    def _key(self, angle: float) -> str:
        angles = self.angles
        for name in self.paths:
            if abs(self._angle(name) - float(angle)) < 1e-6:
                return name
        have = ", ".join(f"{a:g}" for a in angles) or "none"
        raise ConfigError(f"turn angle {float(angle):g} deg is not in env.turns.libraries (angles: {have})")

    def check(self, angle: float) -> None:
        self._key(angle)

    def _load(self, name: str):
        from srbm.library import load_configured

        lib = self._libs.get(name)
        if lib is None:
            lib = load_configured(self.paths[name], f"env.turns.libraries.{name}", "the turn libraries: python -m srbm "
                                  "library=joined_turn_speeds, library=joined_turn_right_speeds")
            path = lib.path
            if name in self._angles:
                turned = self._turned_deg(lib)
                if abs(turned - self._angles[name]) > 1.0:
                    raise ConfigError(f"env.turns.libraries.{name}: {path} turns {turned:.1f} deg, not {name}")
            self._libs[name] = lib
        return lib

    def library(self, angle: float):
        return self._load(self._key(angle))

    @staticmethod
    def _turned_deg(lib) -> float:
        tr = lib.entry(0)
        d = float(quat.yaw(tr.q[-1]) - quat.yaw(tr.q[0]))
        return math.degrees(quat.wrap_angle(d))

    def speed_range(self, angle: float) -> tuple[float, float]:
        return self.library(angle).speed_range

    def reference(self, angle: float, speed: float):
        """The turn at ``speed`` (the blend of the entries around it), as a LoopedReference
        (played once, from its time 0 to its duration)."""
        from srbm.looped_reference import LoopedReference

        key = (float(angle), round(float(speed), 9))
        ref = self._refs.get(key)
        if ref is None:
            ref = self._refs[key] = LoopedReference(self.library(angle).interpolate(float(speed)))
            if len(self._refs) > 64:
                self._refs.pop(next(iter(self._refs)))
        return ref


@dataclass
class TurnCommands:
    """The turn requests of every robot: ``request(i, angle)`` asks the env for a turn (True when
    it is accepted; ``requester`` returns None then, else why not: ``"turning"`` or
    ``"speed"``, kept in ``last_refusal``); ``planned`` holds random_turns' times and angles;
    counters of accepted and refused requests."""

    num: int
    requester: Callable[[int, float], str | None]
    last_refusal: str | None = None
    planned: list = field(default_factory=list)
    step_plan: list = field(default_factory=list)     # command_mix's speed step per robot: (time, goal) or None
    accepted: np.ndarray = None
    refused: np.ndarray = None

    def __post_init__(self) -> None:
        self.planned = [[] for _ in range(self.num)]
        self.step_plan = [None] * self.num
        self.accepted = np.zeros(self.num, int)
        self.refused = np.zeros(self.num, int)

    def reset(self, i: int) -> None:
        self.planned[i] = []
        self.step_plan[i] = None
        self.accepted[i] = self.refused[i] = 0

    def request(self, i: int, angle: float) -> bool:
        self.last_refusal = self.requester(i, float(angle))
        ok = self.last_refusal is None
        if ok:
            self.accepted[i] += 1
        else:
            self.refused[i] += 1
        return ok


def _need(turns) -> TurnCommands:
    if turns is None:
        raise ValueError("turn events are interval events: they need the env's turn commands")
    return turns


@EVENT_TERMS.register("turn")
def turn(sim, i: int, rng: np.random.Generator, *, t: float = 0.0, turns: TurnCommands | None = None,
         time: float = 1.0, angle: float = 90.0) -> None:
    """At episode time ``time`` ask for a turn by ``angle`` degrees (module docstring)."""
    del rng
    if float(t) <= float(time) < float(t) + step_length(sim, i):
        _need(turns).request(i, float(angle))


@EVENT_TERMS.register("random_turns")
def random_turns(sim, i: int, rng: np.random.Generator, *, t: float = 0.0, turns: TurnCommands | None = None,
                 probability: float = 0.5, count=(1, 2), window=(0.5, 4.0), angles=(90.0, -90.0)) -> None:
    """Training's turns: planned at the episode's first step, asked for at their times (module
    docstring); one refused because the robot is still turning is asked for again at the next step."""
    turns = _need(turns)
    dt = step_length(sim, i)
    if float(t) < dt:
        turns.planned[i] = _plan(rng, count, window, angles) if rng.uniform() < float(probability) else []
    _ask_planned(turns, i, float(t), dt)


def _plan(rng: np.random.Generator, count, window, angles) -> list[tuple[float, float]]:
    """``count`` ([lo, hi]) turns at sorted times uniform in ``window``, each to one of ``angles``."""
    n = int(rng.integers(int(count[0]), int(count[1]) + 1))
    times = np.sort(rng.uniform(float(window[0]), float(window[1]), n))
    return [(float(x), float(angles[int(rng.integers(len(angles)))])) for x in times]


def _ask_planned(turns: TurnCommands, i: int, t: float, dt: float) -> None:
    """Ask for robot ``i``'s planned turns that fall in this step; one refused because the robot
    is still turning (or changing speed) is asked for again at the next step."""
    keep = []
    for when, angle in turns.planned[i]:
        if when < t + dt and not turns.request(i, angle) and turns.last_refusal in ("turning", "changing speed"):
            keep.append((t + dt, angle))
        elif when >= t + dt:
            keep.append((when, angle))
    turns.planned[i] = keep


@EVENT_TERMS.register("command_mix")
def command_mix(sim, i: int, rng: np.random.Generator, *, t: float = 0.0, turns: TurnCommands | None = None,
                commands=None, turn_fraction: float = 0.5, step_fraction: float = 0.25, count=(1, 2),
                window=(0.5, 4.0), angles=(90.0, -90.0), step_window=(1.0, 4.0), range=None) -> None:
    """Issue 24's training mix, drawn per episode at its first step: with probability
    ``turn_fraction`` one to two turns (``random_turns``' ``count``, ``window``, ``angles``), else with
    probability ``step_fraction`` one speed step at a time uniform in ``step_window`` to a goal
    uniform in ``range`` (null: the env's commanded-speed range), else plain running."""
    turns = _need(turns)
    if commands is None:
        raise ValueError("command_mix is an interval event: it needs the env's commands")
    dt = step_length(sim, i)
    if float(t) < dt:
        u = rng.uniform()
        turns.planned[i], turns.step_plan[i] = [], None
        if u < float(turn_fraction):
            turns.planned[i] = _plan(rng, count, window, angles)
        elif u < float(turn_fraction) + float(step_fraction):
            lo, hi = commands.speed_range if range is None else (float(range[0]), float(range[1]))
            turns.step_plan[i] = (float(rng.uniform(*step_window)), float(rng.uniform(lo, hi)))
    step = turns.step_plan[i]
    if step is not None and step[0] < float(t) + dt:
        commands.request(i, step[1])
        turns.step_plan[i] = None
    _ask_planned(turns, i, float(t), dt)
