"""A periodic reference built from one :class:`~srbm.trajectory.Trajectory`.

:class:`LoopedReference` repeats a trajectory forever: at time ``t >= 0`` (seconds from the
start of the first loop) it is in loop ``k = floor(t / period)`` at local time
``tau = t - k * period`` and returns the trajectory's state at ``t0 + tau`` with the CoM and
the feet shifted by ``k * displacement`` (``displacement = p[-1] - p[0]``, the CoM advance of
one period). Orientations, velocities and forces are repeated unchanged, so a reference whose
heading changes over one period (a turn) is looped without being rotated.

Interpolation is exactly that of :meth:`Trajectory.sample` (linear inside a mode, slerp for
orientations, the later mode wins on a shared knot, contact from the nearer knot), vectorised:
the knot values (packed into one table), the slerp constants of each knot interval and the
contact tables below are computed once in the constructor, and an evaluation is a
``searchsorted`` plus a few gathers. :class:`ReferenceBatch` evaluates many references at once
(robot ``k`` on reference ``refs[k]`` at ``times[k]``) with the same number of array operations
as one: the environment calls it every policy step for its whole batch.

Besides the trajectory's own fields, :meth:`LoopedReference.at` returns

* ``phase`` in [0, 1): ``tau / period``;
* ``angular_momentum`` (3,): ``inertia @ w``, the SRBM's angular momentum in its body frame;
* ``contact_smooth`` (2,): the contact flag of each foot averaged over a window of
  ``smooth_window`` seconds centred on ``t`` (a box filter: a 0/1 step becomes a linear ramp of
  that width, the piecewise-linear clock used by the clock reward);
* ``swing_progress`` (2,): for a foot in the air, the fraction of the current swing phase that
  has elapsed (0 at lift-off, 1 at touch-down); 0 for a foot in contact.
* ``qpos``, ``qvel`` (only when the trajectory has full-body states): as
  :meth:`Trajectory.sample` gives them, the root position ``qpos[0:3]`` shifted like the CoM.

The last two come from a dense table (``grid_dt`` seconds, default 0.5 ms) of the looped
contact schedule.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from srbm.trajectory import Trajectory

# packed linear fields: name -> (columns, shape of one value)
_PACK = (("p", 3, (3,)), ("v", 3, (3,)), ("w", 3, (3,)), ("foot_pos", 6, (2, 3)),
         ("foot_force", 6, (2, 3)), ("angular_momentum", 3, (3,)))


class LoopedReference:
    """A trajectory repeated forever, advancing by its CoM displacement each loop."""

    def __init__(self, traj: Trajectory, *, smooth_window: float = 0.05, grid_dt: float = 5e-4):
        self.traj = traj
        self.t0 = float(traj.t[0])
        self.period = float(traj.duration)
        if not self.period > 0:
            raise ValueError("a looped reference needs a trajectory of positive duration")
        self.displacement = np.asarray(traj.p[-1] - traj.p[0], dtype=float)
        self.mass = traj.mass
        self.inertia = np.asarray(traj.inertia, dtype=float)
        self.smooth_window = float(smooth_window)

        k = traj.num_knots
        self._t = np.asarray(traj.t, dtype=float) - self.t0
        w = np.asarray(traj.w, dtype=float)
        self._lin = np.concatenate([
            np.asarray(traj.p, float), np.asarray(traj.v, float), w,
            np.asarray(traj.foot_pos, float).reshape(k, 6), np.asarray(traj.foot_force, float).reshape(k, 6),
            w @ self.inertia.T], axis=1)
        self._contact = np.asarray(traj.contact, dtype=bool)
        self._mode = np.asarray(traj.mode_index, dtype=int)

        # slerp constants of the interval (i, i + 1), stored at i (the last knot repeats itself)
        q = np.asarray(traj.q, dtype=float)
        q1 = np.concatenate([q[1:], q[-1:]]).copy()
        dot = np.einsum("ij,ij->i", q, q1)
        q1[dot < 0] *= -1
        dot = np.abs(dot)
        self._q = q
        self._q1 = q1
        self._lerp = dot > 1 - 1e-10
        self._theta = np.arccos(np.minimum(dot, 1.0))
        self._sin = np.where(self._lerp, 1.0, np.sin(self._theta))
        self._build_contact_tables(grid_dt)
        self._single: ReferenceBatch | None = None

    def at(self, time: float | np.ndarray) -> dict[str, np.ndarray]:
        """The reference at time(s) ``t >= 0`` (see the module docstring for the keys)."""
        if self._single is None:
            self._single = ReferenceBatch([self])
        times = np.atleast_1d(np.asarray(time, dtype=float))
        out = self._single.at(times, np.zeros(times.shape[0], dtype=int))
        if self.traj.qpos is not None:
            out.update(self._fullbody_at(np.maximum(times, 0.0)))
        if np.ndim(time) == 0:
            out = {k: v[0] for k, v in out.items()}
        return out

    def com_position(self, time: float) -> np.ndarray:
        """(3,) the CoM position at time ``t >= 0`` (:meth:`at`'s ``p``, without the rest)."""
        if self._single is None:
            self._single = ReferenceBatch([self])
        return self._single.at(np.array([float(time)]), np.zeros(1, dtype=int))["p"][0]

    def _fullbody_at(self, times: np.ndarray) -> dict[str, np.ndarray]:
        """qpos/qvel by :meth:`Trajectory.sample` at the local time, the root position
        (``qpos[0:3]``) shifted by the loops' displacement like the CoM."""
        loops = np.floor(times / self.period)
        tau = times - loops * self.period
        wrap = tau >= self.period
        loops = np.where(wrap, loops + 1, loops)
        tau = np.where(wrap, 0.0, tau)
        sample = self.traj.sample(self.t0 + tau)
        qpos = np.array(sample["qpos"], dtype=float)
        qpos[:, 0:3] += loops[:, None] * self.displacement
        return {"qpos": qpos, "qvel": np.asarray(sample["qvel"])}

    def _build_contact_tables(self, grid_dt: float) -> None:
        n = max(int(np.ceil(self.period / grid_dt)), 8)
        self._grid_n = n
        self._grid_dt = self.period / n
        centres = (np.arange(n) + 0.5) * self._grid_dt
        # contact at the cell centres, by Trajectory.sample's rule
        j = np.minimum(np.searchsorted(self._t, centres, side="right"), self._t.size - 1)
        i = np.maximum(j - 1, 0)
        boundary = self._mode[i] != self._mode[j]
        dt = self._t[j] - self._t[i]
        s = np.where(dt > 0, (centres - self._t[i]) / np.where(dt > 0, dt, 1.0), 0.0)
        i = np.where(boundary, j, i)
        s = np.where(boundary, 0.0, s)
        flags = np.where((s > 0.5)[:, None], self._contact[j], self._contact[i]).astype(float)  # (n, 2)
        # cumulative stance time at the grid edges 0, dt, ..., period (n + 1 values per foot)
        self._cum_contact = np.concatenate([np.zeros((1, 2)), np.cumsum(flags, axis=0) * self._grid_dt])
        progress = np.zeros((n, 2))
        for foot in range(2):
            air = flags[:, foot] < 0.5
            if air.all():
                progress[:, foot] = (np.arange(n) + 0.5) / n
                continue
            if not air.any():
                continue
            # rotate so that the table starts in contact, then find the runs of "in the air"
            start = int(np.flatnonzero(~air)[0])
            rolled = np.concatenate([[False], np.roll(air, -start), [False]]).astype(np.int8)
            edges = np.diff(rolled)
            begins, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
            for b, e in zip(begins, ends):
                cells = (np.arange(b, e) + start) % n
                progress[cells, foot] = (np.arange(e - b) + 0.5) / (e - b)
        self._grid_progress = progress

    def __repr__(self) -> str:
        return (f"LoopedReference(period={self.period:.3f} s, "
                f"displacement={np.round(self.displacement, 3).tolist()})")


class ReferenceBatch:
    """Several looped references evaluated together: ``at(times, which)`` gives, for each k,
    ``refs[which[k]].at(times[k])`` stacked along the first axis."""

    def __init__(self, refs: Sequence[LoopedReference], smooth_window: float | None = None) -> None:
        """``smooth_window`` (s), when given, replaces each reference's own clock window."""
        self.refs = list(refs)
        if not self.refs:
            raise ValueError("ReferenceBatch needs at least one reference")
        knots = [r._t.size for r in self.refs]
        grids = [r._grid_n for r in self.refs]
        self._kstart = np.concatenate([[0], np.cumsum(knots)[:-1]]).astype(int)
        self._kend = self._kstart + np.array(knots)
        self._gstart = np.concatenate([[0], np.cumsum(np.array(grids) + 1)[:-1]]).astype(int)
        self._pstart = np.concatenate([[0], np.cumsum(grids)[:-1]]).astype(int)
        self._gn = np.array(grids)
        self._gdt = np.array([r._grid_dt for r in self.refs])
        self._period = np.array([r.period for r in self.refs])
        self._disp = np.stack([r.displacement for r in self.refs])
        self._window = np.array([r.smooth_window if smooth_window is None else float(smooth_window)
                                 for r in self.refs])
        self._per_loop = np.stack([r._cum_contact[-1] for r in self.refs])
        # time offsets keep the references apart in one sorted knot array
        gaps = np.array([r.period + 1.0 for r in self.refs])
        self._offset = np.concatenate([[0.0], np.cumsum(gaps)[:-1]])
        cat = np.concatenate
        self._t = cat([r._t for r in self.refs])
        self._t_global = cat([r._t + o for r, o in zip(self.refs, self._offset)])
        self._lin = cat([r._lin for r in self.refs])
        self._contact = cat([r._contact for r in self.refs])
        self._mode = cat([r._mode for r in self.refs])
        self._q = cat([r._q for r in self.refs])
        self._q1 = cat([r._q1 for r in self.refs])
        self._lerp = cat([r._lerp for r in self.refs])
        self._theta = cat([r._theta for r in self.refs])
        self._sin = cat([r._sin for r in self.refs])
        self._cum = cat([r._cum_contact for r in self.refs])
        self._progress = cat([r._grid_progress for r in self.refs])
        # the retargeted joint angles per knot (``qpos``), when every reference has them
        self.has_qpos = all(r.traj.qpos is not None for r in self.refs)
        self._qpos = cat([np.asarray(r.traj.qpos, float) for r in self.refs]) if self.has_qpos else None

    def at(self, times: np.ndarray, which: np.ndarray) -> dict[str, np.ndarray]:
        t = np.asarray(times, dtype=float)
        r = np.asarray(which, dtype=int)
        if np.any(t < -1e-12) or not np.all(np.isfinite(t)):
            raise ValueError("a looped reference is defined for finite t >= 0")
        t = np.maximum(t, 0.0)
        period = self._period[r]
        loops = np.floor(t / period)
        tau = t - loops * period
        wrap = tau >= period          # rounding
        loops = np.where(wrap, loops + 1, loops)
        tau = np.where(wrap, 0.0, tau)

        # Trajectory._bracket, vectorised over references
        start, end = self._kstart[r], self._kend[r]
        j = np.searchsorted(self._t_global, tau + self._offset[r], side="right")
        at_end = j >= end
        j = np.minimum(j, end - 1)
        i = np.maximum(j - 1, start)
        boundary = (self._mode[i] != self._mode[j]) & ~at_end
        dt = self._t[j] - self._t[i]
        s = np.where(dt > 0, (tau - self._t[i]) / np.where(dt > 0, dt, 1.0), 0.0)
        i = np.where(at_end, end - 1, np.where(boundary, j, i))
        s = np.where(at_end | boundary, 0.0, s)
        same = i == j

        n = t.shape[0]
        s_ = s[:, None]
        lin = (1 - s_) * self._lin[i] + s_ * self._lin[j]
        out: dict[str, np.ndarray] = {}
        col = 0
        for name, width, shape in _PACK:
            out[name] = lin[:, col:col + width].reshape(n, *shape)
            col += width
        shift = loops[:, None] * self._disp[r]
        out["p"] = out["p"] + shift
        out["foot_pos"] = out["foot_pos"] + shift[:, None, :]

        # slerp between knots i and j (= i + 1 unless the sample sits on a single knot)
        lerp = self._lerp[i] | same
        theta, sin = self._theta[i], self._sin[i]
        a = np.where(lerp, 1 - s, np.sin((1 - s) * theta) / sin)[:, None]
        b = np.where(lerp, s, np.sin(s * theta) / sin)[:, None]
        q0 = self._q[i]
        q = a * q0 + b * np.where(same[:, None], q0, self._q1[i])
        out["q"] = np.where(lerp[:, None], q / np.linalg.norm(q, axis=1, keepdims=True), q)

        out["contact"] = np.where((s > 0.5)[:, None], self._contact[j], self._contact[i])
        out["mode_index"] = self._mode[i]
        out["phase"] = tau / period

        window = self._window[r]
        smooth = window > 0
        half = 0.5 * window
        ramp = (self._stance_time(tau + half, r) - self._stance_time(tau - half, r)) \
            / np.where(smooth, window, 1.0)[:, None]
        out["contact_smooth"] = np.where(smooth[:, None], ramp, out["contact"].astype(float))
        cell = np.clip((tau / self._gdt[r]).astype(int), 0, self._gn[r] - 1)
        out["swing_progress"] = self._progress[self._pstart[r] + cell]
        if self._qpos is not None:
            # joint angles interpolated linearly between the knots (hinges exact; the root and any
            # ball joint's quaternion only approximately: use ``LoopedReference.at`` for a state)
            out["joint_qpos"] = (1 - s_) * self._qpos[i] + s_ * self._qpos[j]
        return out

    def _stance_time(self, x: np.ndarray, r: np.ndarray) -> np.ndarray:
        """Cumulative stance time of each foot from 0 to local time ``x`` (any real), (n, 2)."""
        period = self._period[r]
        extra = np.floor(x / period)
        local = x - extra * period
        u = local / self._gdt[r]
        k = np.clip(np.floor(u).astype(int), 0, self._gn[r] - 1)
        frac = (u - k)[:, None]
        base = self._gstart[r] + k
        value = (1 - frac) * self._cum[base] + frac * self._cum[base + 1]
        return value + extra[:, None] * self._per_loop[r]
