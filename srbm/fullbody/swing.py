"""Foot targets of every knot: stance feet where the trajectory put them, swing feet on a path.

A swing phase of a foot is a maximal run of knots with that foot in the air. It goes from the
lift-off point (the foot's stance location before it) to the touch-down point (its stance
location after it), parameterised by time, s = (t - t_liftoff) / (t_touchdown - t_liftoff):

* horizontally by the smoothstep 3s^2 - 2s^3 (zero velocity at both ends),
* vertically by the clearance bump ``apex * sin^2(pi s)`` (zero height and velocity at both
  ends, ``apex`` at mid-swing) on top of the straight line between the two ground points.

A cyclic trajectory (its end state equals its start state up to a horizontal CoM displacement,
e.g. a running cycle) wraps around: a swing that runs into the end touches down where the
foot's first stance lies one period later, and one that starts the trajectory lifts off from
its last stance one period earlier. A trajectory that knows where its feet stood just outside
it (``meta["footholds"]``, a joined turn's running footholds: srbm/trajectory.py) lifts off from
and lands on those points. Without such a point the trajectory's own swing reference
(``foot_pos``) at the first/last knot of the swing is used. Finally a target too far from the
CoM is pulled toward it (in a jump the ground path is out of reach; the leg then hangs toward
it): the allowed distance blends from the leg length at lift-off to at most ``reach`` at
mid-swing and back to the leg length at touch-down.
"""

from __future__ import annotations

import numpy as np

from srbm.trajectory import Trajectory


def is_cyclic(tr: Trajectory, tol: float = 1e-3) -> bool:
    """End state = start state but for a horizontal CoM shift (the contacts need not match:
    the last knot of a running cycle is the first of the next loop, seen from the other mode)."""
    same = abs(tr.p[-1, 2] - tr.p[0, 2]) < tol and np.allclose(tr.v[-1], tr.v[0], atol=tol) and \
        np.allclose(tr.w[-1], tr.w[0], atol=tol) and abs(abs(float(np.dot(tr.q[-1], tr.q[0]))) - 1) < tol
    return bool(same) and tr.duration > 0


def _runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) index ranges of the True runs of a boolean vector."""
    padded = np.concatenate([[False], flags, [False]]).astype(np.int8)
    edges = np.diff(padded)
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


def foot_targets(tr: Trajectory, apex: float, reach: float) -> np.ndarray:
    """(K, 2, 3) target of each foot point at each knot."""
    targets = np.array(tr.foot_pos, dtype=float)
    cyclic = is_cyclic(tr)
    footholds = tr.meta.get("footholds") or {}
    before, after = footholds.get("before") or [None, None], footholds.get("after") or [None, None]
    shift = tr.p[-1] - tr.p[0]
    shift[2] = 0.0
    period = tr.duration
    k_last = tr.num_knots - 1
    for foot in range(2):
        stance = tr.contact[:, foot]
        has_stance = bool(stance.any())
        for a, b in _runs(~stance):
            # (time, foot point, CoM) at lift-off and at touch-down
            if a > 0:
                t0, p0, c0 = tr.t[a - 1], tr.foot_pos[a - 1, foot], tr.p[a - 1]
            elif before[foot] is not None:
                t0, p0, c0 = tr.t[0], np.asarray(before[foot], float), tr.p[0]
            elif cyclic and has_stance:
                last = int(np.flatnonzero(stance)[-1])
                t0, p0, c0 = tr.t[last] - period, tr.foot_pos[last, foot] - shift, tr.p[last] - shift
            else:
                t0, p0, c0 = tr.t[0], tr.foot_pos[0, foot], tr.p[0]
            if b <= k_last:
                t1, p1, c1 = tr.t[b], tr.foot_pos[b, foot], tr.p[b]
            elif after[foot] is not None:
                t1, p1, c1 = tr.t[k_last], np.asarray(after[foot], float), tr.p[k_last]
            elif cyclic and has_stance:
                first = int(np.flatnonzero(stance)[0])
                t1, p1, c1 = tr.t[first] + period, tr.foot_pos[first, foot] + shift, tr.p[first] + shift
            else:
                t1, p1, c1 = tr.t[k_last], tr.foot_pos[k_last, foot], tr.p[k_last]
            times = tr.t[a:b]
            s = np.clip((times - t0) / (t1 - t0), 0.0, 1.0) if t1 > t0 else np.zeros(b - a)
            h = 3 * s ** 2 - 2 * s ** 3
            bump = np.sin(np.pi * s) ** 2
            path = p0[None, :] + h[:, None] * (p1 - p0)[None, :]
            path[:, 2] += apex * bump
            # a target out of reach hangs toward the CoM: the allowed leg length goes from the
            # lift-off length to ``reach`` (if shorter) at mid-swing and back to the touch-down
            # length, so the path stays continuous with the stance points at both ends
            ends = (1 - h) * np.linalg.norm(p0 - c0) + h * np.linalg.norm(p1 - c1)
            allowed = ends + (np.minimum(reach, ends) - ends) * bump
            leg = path - tr.p[a:b]
            length = np.linalg.norm(leg, axis=1)
            pull = length > allowed
            path[pull] = tr.p[a:b][pull] + leg[pull] * (allowed[pull] / length[pull])[:, None]
            targets[a:b, foot] = path
    return targets
