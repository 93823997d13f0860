"""A synthetic reference provider: hand-made running trajectories (no optimisation needed).

A test and benchmark double, used by the environment's tests and the env benchmarks where no
SRBM library is at hand. The trajectories follow the :class:`~srbm.trajectory.Trajectory` contract
and look like the paper's grounded run, but are *not* dynamically optimal.
"""

from __future__ import annotations

import numpy as np

from srbm.looped_reference import LoopedReference
from srbm.trajectory import Trajectory

MASS = 33.312
INERTIA = np.array([[1.1, 0.0, -0.1], [0.0, 1.0, 0.0], [-0.1, 0.0, 0.4]])


def running_trajectory(speed: float, mode_duration: float = 0.3, knots: int = 16, height: float = 0.9,
                       bounce: float = 0.02, sway: float = 0.03, roll: float = 0.05,
                       half_width: float = 0.13) -> Trajectory:
    """A hand-made grounded run: left stance then right stance, CoM at ``speed`` forward, height
    ``height - bounce cos(2 pi t / T_m)``, lateral sway towards the stance foot, a roll rocking
    ``roll sin(pi t / T_m)``; stance feet at +-``half_width`` under mid-stance, swing feet moving
    linearly from their last stance point to the next (the Trajectory contract)."""
    tm = mode_duration
    period = 2 * tm
    ts, modes = [], []
    for m in range(2):
        local = np.linspace(0.0, tm, knots)
        ts.append(m * tm + local)
        modes.append(np.full(knots, m))
    t = np.concatenate(ts)
    mode = np.concatenate(modes)
    w2 = 2 * np.pi / tm          # height: one bounce per mode
    w1 = np.pi / tm              # sway / roll: one oscillation per period
    p = np.stack([speed * t, sway * np.sin(w1 * t), height - bounce * np.cos(w2 * t)], axis=1)
    v = np.stack([np.full_like(t, speed), sway * w1 * np.cos(w1 * t), bounce * w2 * np.sin(w2 * t)], axis=1)
    a = np.stack([np.zeros_like(t), -sway * w1**2 * np.sin(w1 * t), bounce * w2**2 * np.cos(w2 * t)], axis=1)
    phi = roll * np.sin(w1 * t)
    q = np.stack([np.cos(phi / 2), np.sin(phi / 2), np.zeros_like(t), np.zeros_like(t)], axis=1)
    w = np.stack([roll * w1 * np.cos(w1 * t), np.zeros_like(t), np.zeros_like(t)], axis=1)
    contact = np.stack([mode == 0, mode == 1], axis=1)
    x_left = speed * 0.5 * tm
    x_right = speed * 1.5 * tm
    foot = np.zeros((t.size, 2, 3))
    foot[:, 0, 1] = half_width
    foot[:, 1, 1] = -half_width
    in0 = mode == 0
    s0 = t / tm
    s1 = (t - tm) / tm
    foot[:, 0, 0] = np.where(in0, x_left, x_left + s1 * speed * period)
    foot[:, 1, 0] = np.where(in0, x_right - speed * period + s0 * speed * period, x_right)
    force = np.zeros((t.size, 2, 3))
    grf = MASS * (a + np.array([0, 0, 9.81]))
    force[in0, 0] = grf[in0]
    force[~in0, 1] = grf[~in0]
    return Trajectory(t=t, p=p, q=q, v=v, w=w, contact=contact, foot_pos=foot, foot_force=force,
                      mode_index=mode, modes=["left_stance", "right_stance"], mass=MASS,
                      inertia=INERTIA, meta={"speed": speed, "synthetic": True})


class SyntheticProvider:
    """A reference provider (``speed_range``, ``reference(speed)``) over synthetic runs.

    Its references have no full-body states (``has_fullbody``), so an environment on it must start
    standing and centre its actions on standing (``env.init.mode=standing``, the default
    ``env.pd.centre``); it refuses the others."""

    has_fullbody = False

    def __init__(self, speeds=(0.5, 1.5, 2.5, 3.5)) -> None:
        self.speeds = tuple(float(s) for s in speeds)
        self._cache: dict[float, LoopedReference] = {}

    @property
    def speed_range(self) -> tuple[float, float]:
        return self.speeds[0], self.speeds[-1]

    def reference(self, speed: float) -> LoopedReference:
        key = round(float(speed), 6)
        if key not in self._cache:
            self._cache[key] = LoopedReference(running_trajectory(key))
        return self._cache[key]
