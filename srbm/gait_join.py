"""Where a maneuver meets the running gait (issue 24): the running cycle's state at a touch-down.

A turn taken from running starts and ends in the running gait at the same speed. The state it
joins is the running reference's at a touch-down of its cycle (``run``, 2 steps: stance_left then
stance_right, srbm/to/maneuvers/run.py): the *lead* foot touches down there and the *trail* foot
lifts off (grounded running has no flight). Lead left: phase 0, the cycle's first knot; lead
right: phase 0.5, the first knot of its right stance. The state, in the running heading's frame:

================  ======  ===============================================================
field             unit    what
================  ======  ===============================================================
``z``             m       CoM height
``q``             --      orientation relative to the heading (w, x, y, z)
``v``             m/s     CoM velocity, heading frame
``w``             rad/s   angular velocity, body frame (a heading change leaves it as it is)
``lead_xy``       m       (x, y) from the CoM of the lead foot's ground point, touching down
``trail_xy``      m       (x, y) from the CoM of the trail foot's ground point, lifting off
                          (where it stood during the half cycle before)
``trail_yaw``     rad     the body's yaw, relative to the heading, when the trail foot touched
                          down: the yaw that foot keeps while it stands
================  ======  ===============================================================

and, as data beside the numbers, ``lead`` (0 left, 1 right) and ``qpos``: the retargeted
full-body configuration at that knot (None for a cycle without full-body states).

A joined turn (srbm/to/maneuvers/joined_turn.py) takes the numbers as NLP parameters
(``join_*``, :data:`PARAMETERS`): it starts in this state at its start heading and ends in it
turned by its angle, so that an environment can splice running -> turn -> running in the new
heading at the same phase. :func:`join_errors` measures how far a trajectory's ends are from a
running cycle, SRBM and full body. Plain NumPy (the independent re-check reads it);
:class:`RunningJoins` serves the state at any speed from a running library.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from srbm import rotations
from srbm.trajectory import Trajectory

# the NLP parameters of a joined maneuver, in this order (names as they appear after "<segment>.")
PARAMETERS = ("join_z", "join_qw", "join_qx", "join_qy", "join_qz", "join_vx", "join_vy", "join_vz",
              "join_wx", "join_wy", "join_wz", "join_lead_x", "join_lead_y", "join_trail_x", "join_trail_y",
              "join_trail_yaw")
# a second join's (the state a speed change ends in, srbm/to/maneuvers/joined_speed_change.py)
END_PREFIX = "end_"
END_PARAMETERS = tuple(END_PREFIX + name for name in PARAMETERS)
CYCLE_MODES = ["stance_left", "stance_right"]   # the running cycle a join is read from
FEET = {"left": 0, "right": 1}


def join_knots(cycle: Trajectory, lead: int) -> tuple[int, int]:
    """``(k, k_trail)``: the cycle's knot where ``lead`` touches down, and the knot where the trail
    foot last stood before it (the same instant, seen from the mode before; the cycle's last knot
    for a left lead: one period earlier)."""
    mid = cycle.mode_slices()[1].start
    return (0, cycle.num_knots - 1) if lead == 0 else (mid, mid - 1)


@dataclass(frozen=True)
class GaitJoin:
    """The running gait at a touch-down of its lead foot, in its heading frame (the module's table)."""

    lead: int
    z: float
    q: np.ndarray
    v: np.ndarray
    w: np.ndarray
    lead_xy: np.ndarray
    trail_xy: np.ndarray
    trail_yaw: float
    qpos: np.ndarray | None = None

    @classmethod
    def of_cycle(cls, tr: Trajectory, lead: int = 0) -> "GaitJoin":
        """The join of a running cycle (a ``run`` trajectory of 2 steps, heading 0) at ``lead``'s touch-down."""
        if list(tr.modes) != CYCLE_MODES:
            raise ValueError(f"a join is read from a 2-step running cycle {CYCLE_MODES}, not from modes {list(tr.modes)}")
        heading = float(rotations.yaw(tr.q[0]))
        if abs(heading) > np.radians(10.0):
            raise ValueError(f"the running cycle starts at heading {np.degrees(heading):.1f} deg, not 0")
        k, k_trail = join_knots(tr, lead)
        trail = 1 - lead
        # the trail foot touched down at the start of the other mode (the cycle wraps around)
        k_trail_down = join_knots(tr, trail)[0]
        return cls(lead=int(lead), z=float(tr.p[k, 2]), q=rotations.canonical(tr.q[k]), v=np.array(tr.v[k], float),
                   w=np.array(tr.w[k], float), lead_xy=np.array(tr.foot_pos[k, lead, :2] - tr.p[k, :2], float),
                   trail_xy=np.array(tr.foot_pos[k_trail, trail, :2] - tr.p[k_trail, :2], float),
                   trail_yaw=float(rotations.yaw(tr.q[k_trail_down])),
                   qpos=None if tr.qpos is None else np.array(tr.qpos[k], float))

    def parameters(self) -> dict[str, float]:
        """``{name: value}`` for :data:`PARAMETERS` (a solve's overrides)."""
        values = np.concatenate([[self.z], self.q, self.v, self.w, self.lead_xy, self.trail_xy, [self.trail_yaw]])
        return {name: float(x) for name, x in zip(PARAMETERS, values)}

    @classmethod
    def from_parameters(cls, values, lead: int = 0, prefix: str = "") -> "GaitJoin":
        """The join from a mapping holding :data:`PARAMETERS` (e.g. a solved segment's settings;
        ``prefix`` :data:`END_PREFIX`: a speed change's end join, :data:`END_PARAMETERS`)."""
        x = np.array([float(values[prefix + name]) for name in PARAMETERS])
        return cls(lead=int(lead), z=float(x[0]), q=x[1:5], v=x[5:8], w=x[8:11], lead_xy=x[11:13],
                   trail_xy=x[13:15], trail_yaw=float(x[15]))

    # -------------------------------------------------------------- the state at a heading
    def orientation(self, heading: float) -> np.ndarray:
        """World orientation of the join at ``heading`` (rad)."""
        return rotations.mul(rotations.from_yaw(heading), self.q)

    def velocity(self, heading: float) -> np.ndarray:
        return rotations.yaw_matrix(heading) @ self.v

    def foot(self, which: str, heading: float) -> np.ndarray:
        """(x, y) from the CoM of the ``"lead"`` or ``"trail"`` foot at ``heading``."""
        return rotations.planar(heading) @ (self.lead_xy if which == "lead" else self.trail_xy)


def state_errors(tr: Trajectory, k: int, join: GaitJoin, heading: float) -> dict[str, float]:
    """How far knot ``k`` of ``tr`` is from ``join`` at ``heading``: CoM height (m), velocity (m/s,
    largest component), orientation (rad), angular velocity (rad/s, largest component)."""
    return {"height_m": abs(float(tr.p[k, 2]) - join.z),
            "velocity_mps": float(np.max(np.abs(tr.v[k] - join.velocity(heading)))),
            "orientation_rad": float(rotations.angle(tr.q[k], join.orientation(heading))),
            "angular_velocity_radps": float(np.max(np.abs(tr.w[k] - join.w)))}


def _relative_qpos(tr: Trajectory, k: int, heading: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Knot k's root position from the CoM and root orientation, both in the heading frame, and the
    joints (every qpos entry after the free joint's seven)."""
    qpos = tr.qpos[k]
    turn = rotations.yaw_matrix(-heading)
    return (turn @ (qpos[0:3] - tr.p[k]), rotations.mul(rotations.from_yaw(-heading), qpos[3:7]), qpos[7:])


def join_errors(tr: Trajectory, cycle: Trajectory, angle_deg: float, lead: int = 0,
                kinematics=None, end_cycle: Trajectory | None = None) -> dict[str, dict[str, float]]:
    """How far ``tr``'s first and last knots are from the running ``cycle`` at ``lead``'s
    touch-down (the last from ``end_cycle``'s, where given: a speed change's end speed):
    ``{"start": {...}, "end": {...}}``, each with :func:`state_errors` and

    * ``feet_m``: both feet's ground points from the CoM (``foot_pos - p``: the trajectory's
      stance feet and the footholds its swing feet leave from and land on), against the cycle's
      at the touch-down (the lead foot standing there, the trail foot where it stood);
    * with full-body states in both: ``root_position_m`` (the root from the CoM),
      ``root_orientation_rad``, ``joints_rad`` (largest |difference| of the other qpos entries),
      against the cycle's knot at the touch-down (where a running reference resumes); and with a
      :class:`srbm.fullbody.model.Kinematics`, ``foot_sites_m``: the two foot points from the CoM.

    The end is compared in the heading turned by ``angle_deg``; positions along the ground are
    where the turn takes the runner, so the CoM is compared in height only."""
    k_join, k_trail = join_knots(cycle, lead)
    last = tr.num_knots - 1
    out = {}
    for name, k, heading, cyc in (("start", 0, 0.0, cycle),
                                  ("end", last, float(np.radians(angle_deg)), end_cycle if end_cycle is not None else cycle)):
        join = GaitJoin.of_cycle(cyc, lead)
        ground = np.zeros((2, 3))     # the cycle's feet at the touch-down: both on the ground
        ground[lead] = cyc.foot_pos[k_join, lead] - cyc.p[k_join]
        ground[1 - lead] = cyc.foot_pos[k_trail, 1 - lead] - cyc.p[k_trail]
        errors = state_errors(tr, k, join, heading)
        feet = rotations.yaw_matrix(-heading) @ (tr.foot_pos[k] - tr.p[k]).T
        errors["feet_m"] = float(np.max(np.linalg.norm(feet.T - ground, axis=1)))
        if tr.qpos is not None and cyc.qpos is not None:
            root, quat, joints = _relative_qpos(tr, k, heading)
            root_c, quat_c, joints_c = _relative_qpos(cyc, k_join, 0.0)
            errors.update(root_position_m=float(np.linalg.norm(root - root_c)),
                          root_orientation_rad=float(rotations.angle(quat, quat_c)),
                          joints_rad=float(np.max(np.abs(joints - joints_c))))
            if kinematics is not None:
                feet_full = rotations.yaw_matrix(-heading) @ (kinematics.measure(tr.qpos[k]).feet - tr.p[k]).T
                feet_cycle = kinematics.measure(cyc.qpos[k_join]).feet - cyc.p[k_join]
                errors["foot_sites_m"] = float(np.max(np.linalg.norm(feet_full.T - feet_cycle, axis=1)))
        out[name] = errors
    return out


class RunningJoins:
    """The join at any speed of a running library (:class:`srbm.library.Library` over ``speed``):
    its entry's, or the knot-wise blend of the two around the speed (what the library serves)."""

    def __init__(self, library) -> None:
        if library.parameter != "speed":
            raise ValueError(f"library {library.name!r} is over {library.parameter!r}; a join needs a running library over speed")
        if len(library) == 0:
            raise ValueError(f"library {library.name!r} has no converged entries to join")
        self.library = library

    @property
    def speed_range(self) -> tuple[float, float]:
        return self.library.speed_range

    def at(self, speed: float, lead: int = 0) -> GaitJoin:
        """The join at ``speed`` at the touch-down of foot ``lead`` (0 left, 1 right)."""
        lo, hi = self.speed_range
        if not lo - 1e-9 <= float(speed) <= hi + 1e-9:
            raise ValueError(f"speed={speed:g} is outside the running library {self.library.name!r} "
                             f"({lo:g}-{hi:g} m/s) that the turn joins")
        return GaitJoin.of_cycle(self.library.interpolate(speed=float(speed)), lead)

    def cycle(self, speed: float) -> Trajectory:
        return self.library.interpolate(speed=float(speed))

    def identity(self) -> dict:
        """What a library of joined maneuvers must match to resume: the running library's name and hash."""
        return {"library": self.library.name, "config_hash": self.library.index.get("config_hash")}
