"""A trajectory library on disk: a sweep of one maneuver over one parameter (paper §IV-F).

Layout of a library directory::

    index.json            name, maneuver, parameter, values, the composed config, and one record
                          per finished entry (value, status, converged, iterations, solve time,
                          warm/cold, independent-check violation, file) -- rewritten atomically
    config.yaml           the composed Hydra config that built it
    entries/NNN.npz       the Trajectory of entry NNN (only converged entries have one)
    entries/NNN.warm.npz  the raw NLP solution (x, lam_g, lam_x) to warm-start a neighbour
    com_traces.png, grf/NNN.png, library.rrd

Interpolating between entries (``Library.reference``): every entry of a library has the same
mode sequence and knots per mode, so two neighbouring entries are blended *knot by knot*:
times, positions, velocities, forces and feet linearly, orientations by slerp, with the weight
``s = (value - a) / (b - a)``. Blending the knot times blends each mode's duration, so the
result is time-normalised mode by mode (a mode keeps its phase of the gait). At an entry's own
value (s = 0) the entry is returned unchanged. A blend is a reference, not an exact solution
of the dynamics between two solutions.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from srbm.trajectory import Trajectory, slerp

INDEX = "index.json"


@dataclass
class EntryRecord:
    index: int
    value: float
    status: str
    converged: bool
    iterations: int
    solve_time_s: float
    warm_start: bool
    check_violation: float | None
    file: str | None
    attempts: list

    @classmethod
    def from_dict(cls, d: dict) -> "EntryRecord":
        return cls(**{k: d.get(k) for k in cls.__dataclass_fields__})


class Library:
    def __init__(self, path: Path, index: dict) -> None:
        self.path = Path(path)
        self.index = index
        self.records = [EntryRecord.from_dict(e) for e in index.get("entries", [])]
        good = sorted((r for r in self.records if r.converged and r.file), key=lambda r: r.value)
        self._good = good
        self._cache: dict[int, Trajectory] = {}

    @classmethod
    def load(cls, path) -> "Library":
        path = Path(path)
        if path.is_file():
            path = path.parent
        index_file = path / INDEX
        if not index_file.is_file():
            raise FileNotFoundError(f"{path} is not a library (no {INDEX})")
        return cls(path, json.loads(index_file.read_text()))

    # ------------------------------------------------------------------ contents
    @property
    def name(self) -> str:
        return self.index["name"]

    @property
    def parameter(self) -> str:
        return self.index["parameter"]

    @property
    def maneuver(self) -> str:
        return self.index["maneuver"]

    @property
    def parameters(self) -> np.ndarray:
        """Parameter values of the converged entries, ascending."""
        return np.array([r.value for r in self._good])

    @property
    def failed(self) -> list[EntryRecord]:
        return [r for r in self.records if not r.converged]

    def __len__(self) -> int:
        return len(self._good)

    def entry(self, i: int) -> Trajectory:
        """The i-th converged entry (in ascending parameter order)."""
        if i not in self._cache:
            self._cache[i] = Trajectory.load(self.path / self._good[i].file)
        return self._cache[i]

    def entries(self):
        return [self.entry(i) for i in range(len(self))]

    @property
    def speed_range(self) -> tuple[float, float]:
        values = self.parameters
        return float(values.min()), float(values.max())

    # ------------------------------------------------------------------ interpolation
    def interpolate(self, value: float | None = None, **by_name: float) -> Trajectory:
        """The knot-wise blend of the two entries around ``value`` (see the module docstring)."""
        if by_name:
            if len(by_name) != 1 or self.parameter not in by_name:
                raise KeyError(f"library {self.name!r} is over {self.parameter!r}, not {sorted(by_name)}")
            value = by_name[self.parameter]
        if value is None:
            raise TypeError("give the parameter value, e.g. reference(speed=2.3)")
        values = self.parameters
        if len(values) == 0:
            raise ValueError(f"library {self.name!r} has no converged entries")
        lo, hi = values[0], values[-1]
        if not lo - 1e-9 <= value <= hi + 1e-9:
            raise ValueError(f"{self.parameter}={value} is outside the library's range [{lo}, {hi}]")
        j = int(np.searchsorted(values, value, side="left"))
        if j < len(values) and abs(values[j] - value) < 1e-9:
            return self.entry(j)
        a, b = j - 1, j
        s = float((value - values[a]) / (values[b] - values[a]))
        return blend(self.entry(a), self.entry(b), s, {self.parameter: float(value)})

    def reference(self, value: float | None = None, **by_name: float):
        """A looped reference (``.at(t)`` for any t ≥ 0) at a parameter value between entries."""
        from srbm.reference import LoopedReference

        return LoopedReference(self.interpolate(value, **by_name))


def blend(a: Trajectory, b: Trajectory, s: float, parameters: dict | None = None) -> Trajectory:
    if a.num_knots != b.num_knots or a.modes != b.modes:
        raise ValueError("entries with different mode structures cannot be blended")
    lin = {name: (1 - s) * getattr(a, name) + s * getattr(b, name)
           for name in ("t", "p", "v", "w", "foot_pos", "foot_force")}
    q = np.array([slerp(qa, qb, s) for qa, qb in zip(a.q, b.q)])
    meta = {"maneuver": a.meta.get("maneuver"), "interpolated": True, "blend_weight": s,
            "parameters": parameters or {}, "between": [a.meta.get("parameters"), b.meta.get("parameters")]}
    return Trajectory(**lin, q=q, contact=a.contact, mode_index=a.mode_index, modes=a.modes, mass=a.mass,
                      inertia=a.inertia, gravity=a.gravity, meta=meta)
