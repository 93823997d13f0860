"""The `Trajectory` data contract: a solved SRBM maneuver as plain arrays over K knots.

Conventions (public API, consumed by libraries and the RL side):

* ``t`` (K,) seconds from 0, non-decreasing. A knot shared by two modes is stored once per
  mode with the same time, so forces may jump there.
* ``p`` (K,3) CoM position, world frame, z up, ground at z = 0.
* ``q`` (K,4) unit quaternion, scalar first (w, x, y, z), body -> world.
* ``v`` (K,3) CoM velocity, world frame; ``w`` (K,3) angular velocity, body frame.
* ``contact`` (K,2) bool, foot 0 = left, 1 = right.
* ``foot_pos`` (K,2,3) world frame. A foot in contact stays where it was placed; a foot in
  the air moves linearly in time from its last stance location to its next one (or hangs
  below the CoM by its nominal offset when it has none) -- a swing *reference*, not physics.
* ``foot_force`` (K,2,3) world-frame GRF on the body, zero where not in contact.
* ``mode_index`` (K,) int: the phase number, 0..M-1, rising by one at each transition;
  ``modes`` has one name per phase (names may repeat, e.g. two flights); ``mass``, ``inertia`` (3,3) body frame,
  ``gravity`` (positive number, acting along -z) and ``meta`` (a JSON-able dict).

Interpolation (what :meth:`Trajectory.sample` does, consistent with the collocation): inside a
mode, positions, velocities and forces are linear between knots (forces are collocated
piecewise-linearly, the trapezoidal rule integrates exactly that), orientations are
interpolated by slerp. At a time shared by two modes the later mode wins.
"""

from __future__ import annotations

import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from srbm.io import atomic_write_bytes, json_default

ARRAY_FIELDS = ("t", "p", "q", "v", "w", "contact", "foot_pos", "foot_force", "mode_index", "inertia")
FORCE_INTERPOLATION = "linear within a mode (piecewise-linear collocation)"


@dataclass
class Trajectory:
    t: np.ndarray
    p: np.ndarray
    q: np.ndarray
    v: np.ndarray
    w: np.ndarray
    contact: np.ndarray
    foot_pos: np.ndarray
    foot_force: np.ndarray
    mode_index: np.ndarray
    modes: list[str]
    mass: float
    inertia: np.ndarray
    gravity: float = 9.81
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=float)
        k = self.t.shape[0]
        expected = {"p": (k, 3), "q": (k, 4), "v": (k, 3), "w": (k, 3), "contact": (k, 2),
                    "foot_pos": (k, 2, 3), "foot_force": (k, 2, 3), "mode_index": (k,),
                    "inertia": (3, 3)}
        for name, shape in expected.items():
            value = np.asarray(getattr(self, name))
            if value.shape != shape:
                raise ValueError(f"Trajectory.{name} has shape {value.shape}, expected {shape}")
            setattr(self, name, value)
        self.contact = self.contact.astype(bool)
        self.mode_index = self.mode_index.astype(int)
        self.modes = [str(m) for m in self.modes]
        self.mass = float(self.mass)
        self.gravity = float(self.gravity)
        if np.any(np.diff(self.t) < 0):
            raise ValueError("Trajectory.t must be non-decreasing")

    # ------------------------------------------------------------------ derived quantities
    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def num_knots(self) -> int:
        return int(self.t.shape[0])

    def mode_slices(self) -> list[slice]:
        """Knot ranges of the modes, in order (each mode holds its own copy of shared knots)."""
        bounds = np.flatnonzero(np.diff(self.mode_index)) + 1
        starts = np.concatenate([[0], bounds])
        stops = np.concatenate([bounds, [self.num_knots]])
        return [slice(int(a), int(b)) for a, b in zip(starts, stops)]

    def mode_durations(self) -> np.ndarray:
        return np.array([self.t[s][-1] - self.t[s][0] for s in self.mode_slices()])

    def transition_times(self) -> np.ndarray:
        """Times at which one mode hands over to the next (the dashed lines of a GRF plot)."""
        return np.array([self.t[s][0] for s in self.mode_slices()[1:]])

    def yaw(self) -> np.ndarray:
        w, x, y, z = self.q.T
        return np.unwrap(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))

    # ------------------------------------------------------------------ sampling
    def sample(self, time: float | np.ndarray) -> dict[str, np.ndarray]:
        """State, feet and forces at any time(s) in [t0, t_end], consistent with the knots."""
        times = np.atleast_1d(np.asarray(time, dtype=float))
        out = {name: [] for name in ("p", "q", "v", "w", "contact", "foot_pos", "foot_force")}
        out["mode_index"] = []
        for tau in times:
            i, j, s = self._bracket(tau)
            for name in ("p", "v", "w", "foot_pos", "foot_force"):
                arr = getattr(self, name)
                out[name].append((1 - s) * arr[i] + s * arr[j])
            out["q"].append(slerp(self.q[i], self.q[j], s))
            out["contact"].append(self.contact[j] if s > 0.5 else self.contact[i])
            out["mode_index"].append(self.mode_index[i])
        result = {k: np.asarray(v) for k, v in out.items()}
        if np.ndim(time) == 0:
            result = {k: v[0] for k, v in result.items()}
        return result

    def _bracket(self, tau: float) -> tuple[int, int, float]:
        t0, t1 = self.t[0], self.t[-1]
        if not (t0 - 1e-12 <= tau <= t1 + 1e-12):
            raise ValueError(f"time {tau} outside the trajectory [{t0}, {t1}]")
        tau = min(max(tau, t0), t1)
        # the last knot with t <= tau, then step back over a duplicated (mode-boundary) knot
        # only when tau sits exactly on the final time
        j = int(np.searchsorted(self.t, tau, side="right"))
        if j >= self.num_knots:
            return self.num_knots - 1, self.num_knots - 1, 0.0
        i = j - 1
        if self.mode_index[i] != self.mode_index[j]:  # tau equals a mode boundary time
            return j, j, 0.0
        dt = self.t[j] - self.t[i]
        s = 0.0 if dt <= 0 else (tau - self.t[i]) / dt
        return i, j, float(s)

    # ------------------------------------------------------------------ storage
    def save(self, path: str | os.PathLike) -> Path:
        """Write an ``.npz`` atomically (a temp file in the same folder, then rename)."""
        path = Path(path)
        arrays = {name: getattr(self, name) for name in ARRAY_FIELDS}
        arrays["modes"] = np.array(self.modes)
        arrays["scalars"] = np.array([self.mass, self.gravity])
        header = {"meta": self.meta, "force_interpolation": FORCE_INTERPOLATION, "format": 1}
        arrays["header_json"] = np.array(json.dumps(header, default=json_default))
        buffer = io.BytesIO()
        np.savez(buffer, **arrays)
        return atomic_write_bytes(path, buffer.getvalue())

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Trajectory":
        with np.load(Path(path), allow_pickle=False) as data:
            header = json.loads(str(data["header_json"]))
            mass, gravity = data["scalars"]
            return cls(**{name: data[name] for name in ARRAY_FIELDS},
                       modes=[str(m) for m in data["modes"]], mass=float(mass),
                       gravity=float(gravity), meta=header.get("meta", {}))


def slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    q0 = np.asarray(q0, float)
    q1 = np.asarray(q1, float)
    dot = float(np.dot(q0, q1))
    if dot < 0:
        q1, dot = -q1, -dot
    if dot > 1 - 1e-10:
        out = (1 - s) * q0 + s * q1
        return out / np.linalg.norm(out)
    theta = np.arccos(min(dot, 1.0))
    return (np.sin((1 - s) * theta) * q0 + np.sin(s * theta) * q1) / np.sin(theta)

