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
* ``meta["footholds"]`` (optional): ``{"before": [left, right], "after": [left, right]}``, each a
  world-frame ground point or None: where a foot in the air at the first knot lifted off, and
  where one in the air at the last knot lands (a joined turn's running footholds,
  srbm/gait_join.py). ``foot_pos`` of a swing foot moves from / to them like from one stance
  location to the next, and the retargeting's swing paths start and end there.

Optional full-body states (None when absent; see :mod:`srbm.fullbody`):

* ``qpos`` (K, nq), ``qvel`` (K, nv): the robot's MuJoCo configuration and velocity at each knot.
  ``qpos[0:3]`` is the root's world position (a free joint or x/y/z slides).
* ``qpos_quat`` (n,) int: the qpos addresses where a 4-number quaternion block (w, x, y, z)
  starts (ball joints, the free joint's orientation); every other qpos entry is a plain coordinate.
* ``fullbody``: a dict of per-knot residual arrays of the retargeting (each (K,) or (K, ...)).

Interpolation (what :meth:`Trajectory.sample` does, consistent with the collocation): inside a
mode, positions, velocities and forces are linear between knots (forces are collocated
piecewise-linearly, the trapezoidal rule integrates exactly that), orientations are
interpolated by slerp. At a time shared by two modes the later mode wins. ``qpos`` is
interpolated on the configuration manifold (plain coordinates linearly, quaternion blocks by
slerp), ``qvel`` linearly.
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
from srbm import rotations

ARRAY_FIELDS = ("t", "p", "q", "v", "w", "contact", "foot_pos", "foot_force", "mode_index", "inertia")
FORCE_INTERPOLATION = "linear within a mode (piecewise-linear collocation)"
FULLBODY_PREFIX = "fullbody__"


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
    qpos: np.ndarray | None = None
    qvel: np.ndarray | None = None
    qpos_quat: np.ndarray | None = None
    fullbody: dict[str, np.ndarray] | None = None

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
        self._check_fullbody(k)

    def _check_fullbody(self, k: int) -> None:
        if (self.qpos is None) != (self.qvel is None):
            raise ValueError("Trajectory.qpos and Trajectory.qvel come together (both or neither)")
        if self.qpos is None:
            if self.fullbody is not None:
                raise ValueError("Trajectory.fullbody residuals need qpos/qvel")
            self.qpos_quat = None
            return
        self.qpos = np.asarray(self.qpos, dtype=float)
        self.qvel = np.asarray(self.qvel, dtype=float)
        for name, value in (("qpos", self.qpos), ("qvel", self.qvel)):
            if value.ndim != 2 or value.shape[0] != k:
                raise ValueError(f"Trajectory.{name} has shape {value.shape}, expected ({k}, n)")
        nq = self.qpos.shape[1]
        self.qpos_quat = np.zeros(0, dtype=int) if self.qpos_quat is None else \
            np.asarray(self.qpos_quat, dtype=int).reshape(-1)
        if np.any(self.qpos_quat < 0) or np.any(self.qpos_quat + 4 > nq):
            raise ValueError(f"Trajectory.qpos_quat {self.qpos_quat.tolist()} points outside qpos ({nq})")
        if self.fullbody is not None:
            self.fullbody = {str(name): np.asarray(v) for name, v in self.fullbody.items()}
            for name, v in self.fullbody.items():
                if v.ndim == 0 or v.shape[0] != k:
                    raise ValueError(f"Trajectory.fullbody[{name!r}] has shape {v.shape}, expected ({k}, ...)")

    @property
    def has_fullbody(self) -> bool:
        return self.qpos is not None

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
        return np.unwrap(rotations.yaw(self.q))

    # ------------------------------------------------------------------ sampling
    def sample(self, time: float | np.ndarray) -> dict[str, np.ndarray]:
        """State, feet and forces at any time(s) in [t0, t_end], consistent with the knots
        (vectorized over the times)."""
        times = np.atleast_1d(np.asarray(time, dtype=float))
        brackets = [self._bracket(tau) for tau in times]
        i = np.array([b[0] for b in brackets], dtype=int)
        j = np.array([b[1] for b in brackets], dtype=int)
        s = np.array([b[2] for b in brackets], dtype=float)
        result: dict[str, np.ndarray] = {}
        for name in ("p", "v", "w", "foot_pos", "foot_force"):
            arr = getattr(self, name)
            w = s.reshape(-1, *([1] * (arr.ndim - 1)))
            result[name] = (1 - w) * arr[i] + w * arr[j]
        if self.qpos is not None:
            result["qpos"] = interpolate_qpos(self.qpos[i], self.qpos[j], s, self.qpos_quat)
            result["qvel"] = (1 - s[:, None]) * self.qvel[i] + s[:, None] * self.qvel[j]
        result["q"] = rotations.slerp(self.q[i], self.q[j], s)
        result["contact"] = np.where((s > 0.5)[:, None], self.contact[j], self.contact[i])
        result["mode_index"] = self.mode_index[i]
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
        if self.qpos is not None:
            arrays.update(qpos=self.qpos, qvel=self.qvel, qpos_quat=self.qpos_quat)
            for name, value in (self.fullbody or {}).items():
                arrays[FULLBODY_PREFIX + name] = value
        arrays["header_json"] = np.array(json.dumps(header, default=json_default))
        buffer = io.BytesIO()
        np.savez(buffer, **arrays)
        return atomic_write_bytes(path, buffer.getvalue())

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Trajectory":
        with np.load(Path(path), allow_pickle=False) as data:
            header = json.loads(str(data["header_json"]))
            mass, gravity = data["scalars"]
            full = {}
            if "qpos" in data.files:  # files written before full-body states have none
                residuals = {name[len(FULLBODY_PREFIX):]: data[name] for name in data.files
                             if name.startswith(FULLBODY_PREFIX)}
                full = {"qpos": data["qpos"], "qvel": data["qvel"], "qpos_quat": data["qpos_quat"],
                        "fullbody": residuals or None}
            return cls(**{name: data[name] for name in ARRAY_FIELDS},
                       modes=[str(m) for m in data["modes"]], mass=float(mass),
                       gravity=float(gravity), meta=header.get("meta", {}), **full)


def interpolate_qpos(a: np.ndarray, b: np.ndarray, s: float, quat_starts) -> np.ndarray:
    """Between two configurations (..., nq): plain coordinates linearly, quaternion blocks by
    slerp (vectorized over leading axes, e.g. all knots of a trajectory at once)."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    s = np.asarray(s, float)                 # a scalar, or one fraction per leading row
    w = s[..., None] if s.ndim else s
    out = (1 - w) * a + w * b
    for i in np.asarray(quat_starts if quat_starts is not None else (), dtype=int):
        out[..., i:i + 4] = rotations.slerp(a[..., i:i + 4], b[..., i:i + 4], s)
    return out
