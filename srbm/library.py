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

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from srbm.errors import FileProblem
from srbm.rotations import slerp
from srbm.trajectory import Trajectory, interpolate_qpos

INDEX = "index.json"


def config_hash(identity: dict) -> str:
    """A short, stable hash of what makes a library's entries what they are."""
    return hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()[:16]


def read_index(path: Path) -> dict:
    try:
        index = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise FileProblem(f"{path} is not a readable library index ({type(exc).__name__})") from None
    if not isinstance(index, dict) or not isinstance(index.get("entries"), list) or "parameter" not in index:
        raise FileProblem(f"{path} is not a library index (no parameter or entries)")
    return index


def load_entry(path: Path) -> Trajectory:
    """An entry's Trajectory; a corrupt or truncated file is a one-line FileProblem naming it."""
    try:
        return Trajectory.load(path)
    except FileNotFoundError:
        raise FileProblem(f"{path} is missing") from None
    except Exception as exc:  # zipfile/npz/json/shape errors: all mean "not a usable entry"
        raise FileProblem(f"{path} is corrupt or not a trajectory ({type(exc).__name__}: "
                          f"{str(exc).splitlines()[0][:80] if str(exc) else ''})") from None


def entry_mismatch(tr: Trajectory, record: dict, index: dict) -> str | None:
    """Why an entry file does not belong to its index record (another value or config), or None."""
    parameter = index.get("parameter")
    stored = {k.split(".", 1)[-1]: v for k, v in (tr.meta.get("parameters") or {}).items()}
    value = stored.get(parameter)
    if value is None or not np.isclose(float(value), float(record["value"]), rtol=0, atol=1e-9):
        return f"holds {parameter}={value} but the index lists {parameter}={record['value']}"
    want, have = index.get("config_hash"), tr.meta.get("library_config_hash")
    if want and have and want != have:
        return f"was built from another config (hash {have}, library {want})"
    return None


def entry_problem(directory: Path, record: dict, index: dict) -> str | None:
    """What is wrong with a finished entry's file, or None when it can be served."""
    if not record.get("file"):
        return "has no file"
    path = Path(directory) / record["file"]
    try:
        tr = load_entry(path)
    except FileProblem as exc:
        return str(exc)
    mismatch = entry_mismatch(tr, record, index)
    return f"{path} {mismatch}" if mismatch else None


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
    feasible: bool | None = None        # the full-body verdict (None: not judged)
    kinematics: dict | None = None

    @classmethod
    def from_dict(cls, d: dict) -> "EntryRecord":
        return cls(**{k: d.get(k) for k in cls.__dataclass_fields__})


class Library:
    def __init__(self, path: Path, index: dict) -> None:
        self.path = Path(path)
        self.index = index
        self.records = [EntryRecord.from_dict(e) for e in index.get("entries", [])]
        # served: converged, stored, and not judged infeasible for Cassie (srbm.fullbody)
        good = sorted((r for r in self.records if r.converged and r.file and r.feasible is not False),
                      key=lambda r: r.value)
        self._good = good
        self._cache: dict[int, Trajectory] = {}

    @classmethod
    def load(cls, path) -> "Library":
        path = Path(path)
        if path.is_file():
            path = path.parent
        index_file = path / INDEX
        if not index_file.is_file():
            raise FileProblem(f"{path} is not a library (no {INDEX})")
        return cls(path, read_index(index_file))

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

    @property
    def infeasible(self) -> list[EntryRecord]:
        """Converged entries that Cassie cannot follow: kept on disk, never served."""
        return [r for r in self.records if r.converged and r.feasible is False]

    def __len__(self) -> int:
        return len(self._good)

    def entry_file(self, i: int) -> Path:
        return self.path / self._good[i].file

    def entry(self, i: int) -> Trajectory:
        """The i-th converged entry (in ascending parameter order), checked against the index:
        a file holding another parameter value or built from another config is refused."""
        if i not in self._cache:
            path = self.entry_file(i)
            tr = load_entry(path)
            record = next(e for e in self.index["entries"] if e.get("index") == self._good[i].index)
            mismatch = entry_mismatch(tr, record, self.index)
            if mismatch:
                raise FileProblem(f"{path} {mismatch}; re-run the library build to re-solve it")
            self._cache[i] = tr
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
        if not lo - 1e-9 <= value <= hi + 1e-9:  # (a NaN fails this too)
            raise ValueError(f"{self.parameter}={value} is outside the library's range [{lo:g}, {hi:g}]")
        value = min(max(float(value), lo), hi)   # within the tolerance of an end: that end
        j = int(np.searchsorted(values, value, side="left"))
        if j < len(values) and abs(values[j] - value) >= 1e-9 and j > 0 and abs(values[j - 1] - value) < 1e-9:
            j -= 1
        if j < len(values) and abs(values[j] - value) < 1e-9:
            return self.entry(j)
        a, b = j - 1, j
        s = float((value - values[a]) / (values[b] - values[a]))
        return blend(self.entry(a), self.entry(b), s, {self.parameter: float(value)})

    def reference(self, value: float | None = None, **by_name: float):
        """A looped reference (``.at(t)`` for any t ≥ 0) at a parameter value between entries."""
        from srbm.looped_reference import LoopedReference

        return LoopedReference(self.interpolate(value, **by_name))


def blend(a: Trajectory, b: Trajectory, s: float, parameters: dict | None = None) -> Trajectory:
    if a.num_knots != b.num_knots or a.modes != b.modes:
        raise ValueError("entries with different mode structures cannot be blended")
    lin = {name: (1 - s) * getattr(a, name) + s * getattr(b, name)
           for name in ("t", "p", "v", "w", "foot_pos", "foot_force")}
    q = slerp(a.q, b.q, s)
    meta = {"maneuver": a.meta.get("maneuver"), "interpolated": True, "blend_weight": s,
            "parameters": parameters or {}, "between": [a.meta.get("parameters"), b.meta.get("parameters")]}
    # full-body states, when both entries have them: qpos on the manifold (quaternion blocks by
    # slerp), qvel linearly; a blend's residuals are not measured, so it carries none
    full = {}
    if a.qpos is not None and b.qpos is not None and a.qpos.shape == b.qpos.shape:
        full = {"qpos": interpolate_qpos(a.qpos, b.qpos, s, a.qpos_quat),
                "qvel": (1 - s) * a.qvel + s * b.qvel, "qpos_quat": a.qpos_quat}
    return Trajectory(**lin, q=q, contact=a.contact, mode_index=a.mode_index, modes=a.modes, mass=a.mass,
                      inertia=a.inertia, gravity=a.gravity, meta=meta, **full)


def load_configured(raw: str, setting: str, hint: str) -> "Library":
    """The library a config setting names (a directory; relative: to the working directory, else
    to the repository); a missing or unreadable one is a ConfigError naming ``setting``, with
    ``hint`` (how to build it)."""
    from srbm.errors import ConfigError

    path = Path(str(raw))
    if not path.is_absolute() and not path.exists():
        path = Path(__file__).resolve().parents[1] / path
    try:
        return Library.load(path)
    except FileProblem as exc:
        raise ConfigError(f"{setting}: {exc} ({hint})") from None
