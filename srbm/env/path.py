"""The reference path: the straight line a running reference travels along, and a robot's place
relative to it.

Each robot's path is fixed when its episode starts (:func:`reference_path` of the reference it
starts on) and held as ``StepState.path`` = (x0, y0, heading): it passes through the reference's
loop-mean CoM (x0, y0, m, world frame) at the reference's direction of travel ``heading`` (rad,
the commanded heading), so it runs through the episode's start up to the gait's sideways sway
(< 1 cm for the running library). A speed change mid-episode keeps it (the CoM path continues
across the switch, :mod:`srbm.env.commands`). A state without one (``path`` None, e.g. one built
by hand) has the world x axis, the path of every running reference.

Its users, one definition for all: the ``lateral_drift`` reward, the observation terms
``path_lateral_offset`` and ``path_heading_error`` (:mod:`srbm.env.observations`) and the
evaluations' lateral offset at the end of an episode (:mod:`srbm.rl.eval_episodes`).
"""

from __future__ import annotations

import math

import numpy as np

from srbm import rotations as quat

STILL = 1e-9   # m: a loop displacement below this does not travel; its heading is its start yaw


def reference_path(ref) -> np.ndarray:
    """(3,) the path of a :class:`~srbm.looped_reference.LoopedReference`: its CoM's time average
    over one loop (x0, y0, m) and the heading of its loop displacement (rad; the start yaw of a
    reference that does not travel)."""
    t = np.asarray(ref.traj.t, float)
    xy = np.asarray(ref.traj.p, float)[:, :2]
    origin = np.trapezoid(xy, t, axis=0) / (t[-1] - t[0])
    dx, dy = np.asarray(ref.displacement, float)[:2]
    heading = math.atan2(dy, dx) if math.hypot(dx, dy) > STILL else float(quat.yaw(np.asarray(ref.traj.q[0])))
    return np.array([origin[0], origin[1], heading])


def _path(state) -> np.ndarray:
    """(N, 3) each robot's path (the world x axis where the state has none)."""
    return np.zeros((state.com.shape[0], 3)) if state.path is None else np.asarray(state.path, float)


def lateral_offset(state) -> np.ndarray:
    """(N,) the CoM's offset from its path, perpendicular to the path's heading, left positive (m)."""
    path = _path(state)
    heading = path[:, 2]
    rel = state.com[:, :2] - path[:, :2]
    return -np.sin(heading) * rel[:, 0] + np.cos(heading) * rel[:, 1]


def heading_error(state) -> np.ndarray:
    """(N,) the pelvis heading minus the path's, wrapped to [-pi, pi) (rad, left positive)."""
    return quat.wrap_angle(quat.yaw(state.pelvis_quat) - _path(state)[:, 2])


def commanded_heading(state) -> np.ndarray:
    """(N,) the commanded heading (rad): the target of the last requested turn
    (:mod:`srbm.env.turns`), else the heading frame's yaw (0 without turns)."""
    if state.target_heading is not None:
        return np.asarray(state.target_heading, float)
    if state.heading is not None:
        return np.asarray(state.heading, float)
    return np.zeros(np.shape(state.pelvis_quat)[0])
