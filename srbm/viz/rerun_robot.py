"""A MuJoCo robot (Cassie) in Rerun (rerun-sdk 0.41): its meshes once, its body poses per frame.

Layout of what :meth:`RobotScene.log` writes under ``<root>`` (e.g. ``maneuver/world/robot``)::

    <root>/<body>              Transform3D: the body's world pose (mj_kinematics)   on the timeline
    <root>/<body>/<mesh>       Transform3D: the geom's pose in its body, + Mesh3D    static

Only the body poses go on the timeline (one ``send_columns`` per body); the meshes are logged
once, static. For many robots at once (a library) :meth:`RobotScene.log_instances` logs each
mesh once and draws it at every robot's pose with ``InstancePoses3D``::

    <root>/<mesh>              Mesh3D static; InstancePoses3D (one per robot)        on the timeline

The meshes come from the compiled model (``mesh_vert``, ``mesh_face``): the vertices MuJoCo read
from the model's mesh files (for ``cassie.xml`` the STL files in its ``meshdir``), with the
model's ``scale`` (the right leg's mirror images) and MuJoCo's re-centring already applied, so
the geom's ``geom_pos``/``geom_quat`` place them exactly where MuJoCo simulates them. That is
why this draws ``Mesh3D`` and not ``Asset3D``: an asset of the raw file would need the mirror as
a negative scale plus the inverse of the re-centring, and a model compiled from MuJoCo Menagerie
need not come with the files' paths. Nothing is copied from the model's files to disk.
"""

from __future__ import annotations

import functools
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr

from srbm.rotations import xyzw as _xyzw

MIN_ALPHA = 0.05  # geoms more transparent than this (collision shapes) are not drawn


@dataclass(frozen=True)
class RobotMesh:
    """One mesh geom: triangles in the geom frame, where it sits on its body, its colour."""
    geom: int
    body: int
    name: str
    vertices: np.ndarray    # (V, 3) float32, geom frame
    triangles: np.ndarray   # (F, 3) uint32
    normals: np.ndarray     # (V, 3) float32, area-weighted vertex normals
    color: tuple[int, int, int, int]
    pos: np.ndarray         # (3,) geom position in the body frame
    quat: np.ndarray        # (4,) geom orientation in the body frame, w x y z

    def archetype(self, color: Sequence[int] | None = None) -> rr.Mesh3D:
        rgba = tuple(color) if color is not None else self.color
        return rr.Mesh3D(vertex_positions=self.vertices, triangle_indices=self.triangles,
                         vertex_normals=self.normals, albedo_factor=rgba)


def _vertex_normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Per-vertex normals: the sum of the adjacent faces' area vectors, normalised."""
    a, b, c = (vertices[triangles[:, i]] for i in range(3))
    face = np.cross(b - a, c - a)
    normals = np.zeros_like(vertices)
    for i in range(3):
        np.add.at(normals, triangles[:, i], face)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return (normals / np.where(length > 0, length, 1.0)).astype(np.float32)


def _geom_color(model, geom: int) -> tuple[int, int, int, int]:
    """The geom's material colour (else its own rgba), as RGBA bytes."""
    mat = int(model.geom_matid[geom])
    rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[geom]
    return tuple(int(round(255 * float(c))) for c in np.clip(rgba, 0.0, 1.0))


def robot_meshes(model) -> tuple[RobotMesh, ...]:
    """Every visible mesh geom of ``model`` on a moving body (the world's geoms are scenery)."""
    import mujoco

    meshes, used = [], set()
    for g in range(model.ngeom):
        mesh = int(model.geom_dataid[g])
        body = int(model.geom_bodyid[g])
        if (model.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH or mesh < 0 or body == 0
                or _geom_color(model, g)[3] < 255 * MIN_ALPHA):
            continue
        v0, nv = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
        f0, nf = int(model.mesh_faceadr[mesh]), int(model.mesh_facenum[mesh])
        vertices = np.asarray(model.mesh_vert[v0:v0 + nv], dtype=np.float32)
        triangles = np.asarray(model.mesh_face[f0:f0 + nf], dtype=np.uint32)
        name = _entity_part(model.geom(g).name or model.mesh(mesh).name or f"geom{g}")
        while name in used:
            name = f"{name}_{g}"
        used.add(name)
        meshes.append(RobotMesh(g, body, name, vertices, triangles,
                                _vertex_normals(vertices, triangles), _geom_color(model, g),
                                np.array(model.geom_pos[g], dtype=float),
                                np.array(model.geom_quat[g], dtype=float)))
    return tuple(meshes)


def _entity_part(name: str) -> str:
    safe = "".join(c if c.isalnum() or c in "_.-" else "_" for c in str(name)).strip("_")
    return safe or "unnamed"


class RobotScene:
    """A compiled MuJoCo model made ready for Rerun: its meshes, and poses from qpos."""

    def __init__(self, model, color: Sequence[int] | None = None) -> None:
        import mujoco

        self.model = model
        self.data = mujoco.MjData(model)
        self.meshes = robot_meshes(model)
        self.color = tuple(color) if color is not None else None
        self.bodies = tuple(sorted({m.body for m in self.meshes}))
        self.body_names = {b: _entity_part(model.body(b).name or f"body{b}") for b in self.bodies}

    @property
    def nq(self) -> int:
        return int(self.model.nq)

    # ------------------------------------------------------------------ kinematics
    def check_qpos(self, qpos: np.ndarray) -> np.ndarray:
        qpos = np.asarray(qpos, dtype=float)
        if qpos.ndim != 2 or qpos.shape[1] != self.nq:
            raise ValueError(f"qpos has shape {qpos.shape}, the robot model needs (T, {self.nq})")
        if not np.all(np.isfinite(qpos)):
            raise ValueError("qpos holds NaN/inf")
        return qpos

    def body_poses(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World positions (T, B, 3) and quaternions (T, B, 4, w x y z) of :attr:`bodies`."""
        import mujoco

        qpos = self.check_qpos(qpos)
        bodies = list(self.bodies)
        xpos = np.empty((len(qpos), len(bodies), 3))
        xquat = np.empty((len(qpos), len(bodies), 4))
        for k, q in enumerate(qpos):
            self.data.qpos[:] = q
            mujoco.mj_kinematics(self.model, self.data)
            xpos[k] = self.data.xpos[bodies]
            xquat[k] = self.data.xquat[bodies]
        return xpos, xquat

    def geom_poses(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World positions (T, G, 3) and quaternions (T, G, 4, w x y z) of the drawn geoms."""
        import mujoco

        qpos = self.check_qpos(qpos)
        geoms = [m.geom for m in self.meshes]
        pos = np.empty((len(qpos), len(geoms), 3))
        quat = np.empty((len(qpos), len(geoms), 4))
        for k, q in enumerate(qpos):
            self.data.qpos[:] = q
            mujoco.mj_kinematics(self.model, self.data)
            pos[k] = self.data.geom_xpos[geoms]
            for i, g in enumerate(geoms):
                mujoco.mju_mat2Quat(quat[k, i], self.data.geom_xmat[g])
        return pos, quat

    # ------------------------------------------------------------------ one robot
    def log_meshes(self, rec: rr.RecordingStream, root: str) -> None:
        """Each mesh once (static) under its body, placed by the geom's pose in the body."""
        for mesh in self.meshes:
            path = f"{root}/{self.body_names[mesh.body]}/{mesh.name}"
            rec.log(path, rr.Transform3D(translation=mesh.pos, quaternion=_xyzw(mesh.quat)),
                    static=True)
            rec.log(path, mesh.archetype(self.color), static=True)

    def send_poses(self, rec: rr.RecordingStream, root: str, times: np.ndarray,
                   qpos: np.ndarray, timeline: str = "time") -> None:
        """The body poses at ``times`` (s) from ``qpos (T, nq)``: one column send per body."""
        times = np.asarray(times, dtype=float)
        xpos, xquat = self.body_poses(qpos)
        if len(times) != len(xpos):
            raise ValueError(f"{len(times)} times but {len(xpos)} qpos rows")
        index = rr.TimeColumn(timeline, duration=times)
        for i, body in enumerate(self.bodies):
            rec.send_columns(f"{root}/{self.body_names[body]}", indexes=[index],
                             columns=rr.Transform3D.columns(translation=xpos[:, i],
                                                            quaternion=_xyzw(xquat[:, i])))

    def log(self, rec: rr.RecordingStream, root: str, times: np.ndarray, qpos: np.ndarray,
            timeline: str = "time") -> None:
        """Meshes once and body poses per frame (see the module docstring)."""
        root = root.strip("/")
        self.check_qpos(qpos)
        self.log_meshes(rec, root)
        self.send_poses(rec, root, times, qpos, timeline)

    # ------------------------------------------------------------------ many robots
    def log_instances(self, rec: rr.RecordingStream, root: str, times: np.ndarray,
                      qpos: Sequence[np.ndarray], timeline: str = "time") -> None:
        """Several robots on one timeline, each mesh logged once: ``qpos[r]`` is robot r's
        (T, nq) configuration at ``times`` (hold a robot's last row past its end)."""
        root = root.strip("/")
        times = np.asarray(times, dtype=float)
        poses = [self.geom_poses(q) for q in qpos]
        if any(len(p[0]) != len(times) for p in poses):
            raise ValueError(f"every robot needs one qpos row per time ({len(times)})")
        robots = len(poses)
        index = rr.TimeColumn(timeline, duration=times)
        for i, mesh in enumerate(self.meshes):
            path = f"{root}/{mesh.name}"
            rec.log(path, mesh.archetype(self.color), static=True)
            pos = np.stack([p[0][:, i] for p in poses], axis=1).reshape(-1, 3)   # (T*R, 3)
            quat = np.stack([p[1][:, i] for p in poses], axis=1).reshape(-1, 4)
            columns = rr.InstancePoses3D.columns(translations=pos, quaternions=_xyzw(quat))
            rec.send_columns(path, indexes=[index], columns=columns.partition([robots] * len(times)))


# ---------------------------------------------------------------------- finding the model
@functools.lru_cache(maxsize=4)
def _scene_from_file(path: str) -> RobotScene:
    from srbm.robot_model import load_model

    return RobotScene(load_model(path))  # a file that does not load: one-line error


def robot_scene(robot=None) -> RobotScene:
    """A :class:`RobotScene` from a scene, an ``MjModel``, an MJCF path, a robot description
    (:class:`srbm.robot_model.RobotModel`: its model file, found as the rest of the package finds
    it, :func:`srbm.robot_model.resolve_mjcf`), or None (the default robot's). Scenes of files
    are cached."""
    from srbm.robot_model import RobotModel, load_model, resolve_mjcf

    if isinstance(robot, RobotScene):
        return robot
    description = robot if isinstance(robot, RobotModel) else None
    if robot is not None and description is None and not isinstance(robot, (str, os.PathLike)):
        return RobotScene(robot)  # an MjModel
    path = resolve_mjcf(None, description) if description is not None else resolve_mjcf(robot)
    if path is not None:
        return _scene_from_file(str(Path(path).resolve()))
    return RobotScene(load_model(None, description))


def robot_scene_or_none(robot=None) -> RobotScene | None:
    """:func:`robot_scene`, or None (with one line on stderr) when no model can be found:
    a recording then shows the SRBM without the robot rather than failing."""
    from srbm.robot_model import RobotModelNotFound

    try:
        return robot_scene(robot)
    except (RobotModelNotFound, ValueError, OSError) as exc:
        print(f"srbm: the recording shows no robot: {exc}", file=sys.stderr)
        return None
