"""Uneven ground: the floor as a MuJoCo height field, shaped per robot by the ``terrain`` event.

With ``env.terrain.enabled`` the model's floor geom (``floor``) becomes a height field of
``length`` x ``width`` m at ``resolution`` m per cell, reaching ``max_depth`` below and
``max_height`` above z = 0. It is flat at z = 0 unless a ``terrain`` event term shapes it. The
terrain has its own frame, placed at every reset so that its x = 0 is the robot's start (the
pelvis x; the field reaches ``back`` m behind it) and its y = 0 is the world's. A terrain is then
the same under every start phase and speed.

The ``terrain`` event (mode ``reset``, from the robot's generator) sets the heights in that frame:

* bumps: heights uniform in ±``amplitude`` m on a grid of ``bump_size`` m, interpolated
  bilinearly between the grid points, none within ``flat`` m of the start (a linear ramp over the
  next ``bump_size`` m);
* a step of ``step_height`` m (up if > 0, down if < 0) at ``step_at`` m ahead of the start, and
  everything beyond it raised or lowered by that much.

Every robot has its own model, so each has its own terrain. A model loaded from MuJoCo Menagerie
has no file to edit: the terrain needs ``robot.mjcf`` (a file).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Mapping

import mujoco
import numpy as np

from srbm.env.events import EVENT_TERMS

HFIELD = "terrain"


@dataclass(frozen=True)
class Terrain:
    """The height field's geometry (see the module docstring)."""

    length: float
    width: float
    resolution: float
    back: float
    max_height: float
    max_depth: float

    @classmethod
    def from_config(cls, cfg) -> Terrain:
        get = cfg.get if isinstance(cfg, Mapping) else functools.partial(getattr, cfg)
        t = cls(*(float(get(k)) for k in ("length", "width", "resolution", "back", "max_height", "max_depth")))
        if not (t.length > 0 and t.width > 0 and 0 < t.resolution < min(t.length, t.width)):
            raise ValueError(f"env.terrain: length, width > 0 and 0 < resolution < both, got {t}")
        if not (t.max_height > 0 and t.max_depth > 0 and 0 <= t.back < t.length):
            raise ValueError(f"env.terrain: max_height, max_depth > 0 and 0 <= back < length, got {t}")
        return t

    @property
    def ncol(self) -> int:        # along x
        return int(round(self.length / self.resolution)) + 1

    @property
    def nrow(self) -> int:        # along y
        return int(round(self.width / self.resolution)) + 1

    @property
    def x(self) -> np.ndarray:
        """(ncol,) the columns' x in the terrain frame (0: the robot's start)."""
        return np.linspace(-self.back, self.length - self.back, self.ncol)

    @property
    def y(self) -> np.ndarray:
        return np.linspace(-0.5 * self.width, 0.5 * self.width, self.nrow)

    @property
    def span(self) -> float:
        return self.max_height + self.max_depth

    def data(self, heights: np.ndarray) -> np.ndarray:
        """(nrow * ncol,) MuJoCo's normalized hfield data for heights (nrow, ncol) in m."""
        h = np.asarray(heights, float)
        if h.min() < -self.max_depth - 1e-9 or h.max() > self.max_height + 1e-9:
            raise ValueError(f"terrain heights {h.min():.3f}..{h.max():.3f} m are outside env.terrain's "
                             f"[-max_depth, max_height] = [{-self.max_depth:g}, {self.max_height:g}] m")
        return np.clip((h + self.max_depth) / self.span, 0.0, 1.0).reshape(-1)

    def build(self, spec) -> mujoco.MjModel:
        """The model of ``spec`` (an ``MjSpec``, or a model file's path) with its floor geom turned
        into this height field (flat at 0)."""
        if not isinstance(spec, mujoco.MjSpec):
            spec = mujoco.MjSpec.from_file(str(spec))
        floor = spec.geom("floor")
        if floor is None:
            raise ValueError("the model has no geom named 'floor' to turn into a terrain")
        spec.add_hfield(name=HFIELD, size=[0.5 * self.length, 0.5 * self.width, self.span, 0.1],
                        nrow=self.nrow, ncol=self.ncol, userdata=[0.0] * (self.nrow * self.ncol))
        floor.type = mujoco.mjtGeom.mjGEOM_HFIELD
        floor.hfieldname = HFIELD
        floor.pos = [0.5 * self.length - self.back, 0.0, -self.max_depth]
        model = spec.compile()
        model.hfield_data[:] = self.data(np.zeros((self.nrow, self.ncol)))
        return model

    def place(self, model: mujoco.MjModel, floor: int, x0: float) -> None:
        """The terrain frame's origin at world x = ``x0`` (y = 0)."""
        model.geom_pos[floor] = [x0 + 0.5 * self.length - self.back, 0.0, -self.max_depth]

    def origin(self, model: mujoco.MjModel, floor: int) -> float:
        """The world x of the terrain frame's origin (what :meth:`place` set)."""
        return float(model.geom_pos[floor, 0]) - 0.5 * self.length + self.back

    def heights(self, model: mujoco.MjModel) -> np.ndarray:
        """(nrow, ncol) the model's heights in m."""
        return (np.asarray(model.hfield_data, float) * self.span - self.max_depth).reshape(self.nrow, self.ncol)


def bump_heights(terrain: Terrain, rng: np.random.Generator, amplitude: float, bump_size: float,
                 flat: float) -> np.ndarray:
    """(nrow, ncol) random bumps (module docstring)."""
    if amplitude == 0:
        return np.zeros((terrain.nrow, terrain.ncol))
    if not bump_size > 0:
        raise ValueError(f"terrain: bump_size must be > 0 m, got {bump_size}")
    gx = np.arange(-terrain.back, terrain.length - terrain.back + bump_size, bump_size)
    gy = np.arange(-0.5 * terrain.width, 0.5 * terrain.width + bump_size, bump_size)
    grid = rng.uniform(-amplitude, amplitude, size=(gy.size, gx.size))
    # bilinear: along x for every grid row, then along y
    along_x = np.stack([np.interp(terrain.x, gx, row) for row in grid])            # (gy, ncol)
    heights = np.stack([np.interp(terrain.y, gy, col) for col in along_x.T], axis=1)   # (nrow, ncol)
    ramp = np.clip((terrain.x - flat) / bump_size, 0.0, 1.0)
    ramp[terrain.x < -flat] = 0.0
    return heights * ramp[None, :]


@EVENT_TERMS.register("terrain")
def terrain(sim, i: int, rng: np.random.Generator, amplitude: float = 0.03, bump_size: float = 0.3,
            flat: float = 0.5, step_height: float = 0.0, step_at: float | None = None) -> None:
    """Robot ``i``'s terrain: bumps and a step (module docstring)."""
    grid = getattr(sim, "terrain", None)
    if grid is None:
        raise ValueError("the terrain event needs a height-field floor: env.terrain.enabled=true")
    heights = bump_heights(grid, rng, float(amplitude), float(bump_size), float(flat))
    if step_at is not None and step_height:
        heights = heights + np.where(grid.x >= float(step_at), float(step_height), 0.0)[None, :]
    sim.models[i].hfield_data[:] = grid.data(heights)
