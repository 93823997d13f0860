"""A periodic reference built from one :class:`~srbm.trajectory.Trajectory`.

:class:`LoopedReference` repeats a trajectory forever: at time ``t >= 0`` (seconds from the
start of the first loop) it is in loop ``k = floor(t / period)`` at local time
``tau = t - k * period`` and returns the trajectory's state at ``t0 + tau`` with the CoM and
the feet shifted by ``k * displacement`` (``displacement = p[-1] - p[0]``, the CoM advance of
one period). Orientations, velocities and forces are repeated unchanged, so a reference whose
heading changes over one period (a turn) is looped without being rotated.

Interpolation is exactly that of :meth:`Trajectory.sample` (linear inside a mode, slerp for
orientations, the later mode wins on a shared knot, contact from the nearer knot) but
vectorised over any array of times: the knot intervals and the slerp constants of each interval
are tabulated once in the constructor, and each call is a ``searchsorted`` plus gathers. The
environment calls it every policy step for every robot.

Besides the trajectory's own fields, :meth:`LoopedReference.at` returns

* ``phase`` in [0, 1): ``tau / period``;
* ``angular_momentum`` (3,): ``inertia @ w``, the SRBM's angular momentum in its body frame;
* ``contact_smooth`` (2,): the contact flag of each foot averaged over a window of
  ``smooth_window`` seconds centred on ``t`` (a box filter: a 0/1 step becomes a linear ramp of
  that width, the piecewise-linear clock used by the clock reward);
* ``swing_progress`` (2,): for a foot in the air, the fraction of the current swing phase that
  has elapsed (0 at lift-off, 1 at touch-down); 0 for a foot in contact.

The last two come from a dense table (``grid_dt`` seconds, default 0.5 ms) of the looped
contact schedule, built once.
"""

from __future__ import annotations

import numpy as np

from srbm.trajectory import Trajectory

_FIELDS_LINEAR = ("p", "v", "w", "foot_pos", "foot_force")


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

        t = np.asarray(traj.t, dtype=float) - self.t0
        self._t = t
        k = t.shape[0]
        self._arrays = {name: np.asarray(getattr(traj, name), dtype=float) for name in _FIELDS_LINEAR}
        self._contact = np.asarray(traj.contact, dtype=bool)
        self._mode = np.asarray(traj.mode_index, dtype=int)
        self._angmom = self._arrays["w"] @ self.inertia.T

        # slerp constants for the interval (i, i + 1): sign-aligned end quaternion, angle, and
        # whether the interval is short enough for normalised linear interpolation
        q = np.asarray(traj.q, dtype=float)
        q0 = q[:-1]
        q1 = q[1:].copy()
        dot = np.einsum("ij,ij->i", q0, q1)
        flip = dot < 0
        q1[flip] *= -1
        dot = np.abs(dot)
        self._q = q
        self._q1 = q1
        self._lerp = dot > 1 - 1e-10
        self._theta = np.arccos(np.minimum(dot, 1.0))
        self._sin = np.where(self._lerp, 1.0, np.sin(self._theta))

        self._build_contact_tables(grid_dt)

    # ------------------------------------------------------------------ evaluation
    def _bracket(self, tau: np.ndarray):
        """Vectorised :meth:`Trajectory._bracket` for local times ``tau`` in [0, period]."""
        n = self._t.shape[0]
        j = np.searchsorted(self._t, tau, side="right")
        at_end = j >= n
        j = np.minimum(j, n - 1)
        i = np.maximum(j - 1, 0)
        boundary = (self._mode[i] != self._mode[j]) & ~at_end
        dt = self._t[j] - self._t[i]
        with np.errstate(invalid="ignore", divide="ignore"):
            s = np.where(dt > 0, (tau - self._t[i]) / np.where(dt > 0, dt, 1.0), 0.0)
        i = np.where(at_end, n - 1, np.where(boundary, j, i))
        s = np.where(at_end | boundary, 0.0, s)
        return i, j, s

    def _slerp(self, i: np.ndarray, j: np.ndarray, s: np.ndarray) -> np.ndarray:
        same = i == j
        ii = np.minimum(i, self._q1.shape[0] - 1)
        q0 = self._q[i]
        q1 = self._q1[ii]
        lerp = self._lerp[ii] | same
        theta = self._theta[ii]
        sin = self._sin[ii]
        with np.errstate(invalid="ignore", divide="ignore"):
            a = np.where(lerp, 1 - s, np.sin((1 - s) * theta) / sin)[:, None]
            b = np.where(lerp, s, np.sin(s * theta) / sin)[:, None]
        out = a * q0 + b * np.where(same[:, None], q0, q1)
        return np.where(lerp[:, None], out / np.linalg.norm(out, axis=1, keepdims=True), out)

    def at(self, time: float | np.ndarray) -> dict[str, np.ndarray]:
        """The reference at time(s) ``t >= 0`` (see the module docstring for the keys)."""
        times = np.atleast_1d(np.asarray(time, dtype=float))
        if np.any(times < -1e-12) or not np.all(np.isfinite(times)):
            raise ValueError("a looped reference is defined for finite t >= 0")
        times = np.maximum(times, 0.0)
        loops = np.floor(times / self.period)
        tau = times - loops * self.period
        # guard against tau == period from rounding
        wrap = tau >= self.period
        loops = np.where(wrap, loops + 1, loops)
        tau = np.where(wrap, 0.0, tau)
        i, j, s = self._bracket(tau)
        s_ = s[:, None]
        out: dict[str, np.ndarray] = {}
        for name in ("p", "v", "w"):
            arr = self._arrays[name]
            out[name] = (1 - s_) * arr[i] + s_ * arr[j]
        for name in ("foot_pos", "foot_force"):
            arr = self._arrays[name]
            out[name] = (1 - s_[:, :, None]) * arr[i] + s_[:, :, None] * arr[j]
        shift = loops[:, None] * self.displacement
        out["p"] = out["p"] + shift
        out["foot_pos"] = out["foot_pos"] + shift[:, None, :]
        out["q"] = self._slerp(i, j, s)
        out["angular_momentum"] = (1 - s_) * self._angmom[i] + s_ * self._angmom[j]
        out["contact"] = np.where((s > 0.5)[:, None], self._contact[j], self._contact[i])
        out["mode_index"] = self._mode[i]
        out["phase"] = tau / self.period
        if self.smooth_window > 0:
            half = 0.5 * self.smooth_window
            out["contact_smooth"] = (self._stance_time(tau + half) - self._stance_time(tau - half)) \
                / self.smooth_window
        else:
            out["contact_smooth"] = out["contact"].astype(float)
        out["swing_progress"] = self._swing_progress(tau)
        if np.ndim(time) == 0:
            out = {k: v[0] for k, v in out.items()}
        return out

    # ------------------------------------------------------------------ contact tables
    def _build_contact_tables(self, grid_dt: float) -> None:
        n = max(int(np.ceil(self.period / grid_dt)), 8)
        self._grid_n = n
        self._grid_dt = self.period / n
        centres = (np.arange(n) + 0.5) * self._grid_dt
        i, j, s = self._bracket(centres)
        flags = np.where((s > 0.5)[:, None], self._contact[j], self._contact[i]).astype(float)  # (n, 2)
        self._grid_flags = flags
        # cumulative stance time at the grid edges 0, dt, ..., period (n + 1 values per foot)
        self._cum_contact = np.concatenate([np.zeros((1, 2)), np.cumsum(flags, axis=0) * self._grid_dt])
        self._cum_per_loop = self._cum_contact[-1]
        # swing progress at grid cells: cyclic runs of "not in contact"
        progress = np.zeros((n, 2))
        for foot in range(2):
            air = flags[:, foot] < 0.5
            if air.all():
                progress[:, foot] = (np.arange(n) + 0.5) / n
                continue
            if not air.any():
                continue
            # rotate so that the table starts in contact, then walk the runs
            start = int(np.flatnonzero(~air)[0])
            rolled = np.roll(air, -start)
            idx = 0
            while idx < n:
                if not rolled[idx]:
                    idx += 1
                    continue
                end = idx
                while end < n and rolled[end]:
                    end += 1
                length = end - idx
                cells = (np.arange(idx, end) + start) % n
                progress[cells, foot] = (np.arange(length) + 0.5) / length
                idx = end
        self._grid_progress = progress

    def _stance_time(self, tau: np.ndarray) -> np.ndarray:
        """Cumulative stance time of each foot from 0 to ``tau`` (any real ``tau``), (n, 2)."""
        cum = self._cum_contact
        extra = np.floor(tau / self.period)
        local = tau - extra * self.period
        x = local / self._grid_dt
        k = np.clip(np.floor(x).astype(int), 0, self._grid_n - 1)
        frac = (x - k)[:, None]
        value = (1 - frac) * cum[k] + frac * cum[k + 1]
        return value + extra[:, None] * self._cum_per_loop

    def _swing_progress(self, tau: np.ndarray) -> np.ndarray:
        k = np.clip((tau / self._grid_dt).astype(int), 0, self._grid_n - 1)
        return self._grid_progress[k]

    def __repr__(self) -> str:
        return (f"LoopedReference(period={self.period:.3f} s, "
                f"displacement={np.round(self.displacement, 3).tolist()})")
