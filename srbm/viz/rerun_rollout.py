"""A simulated robot beside its SRBM reference, in Rerun: the recording of ``task=rollout``
and of ``task=eval`` (both handed over by :mod:`srbm.viz.rollout_recordings`).

Layout of what :func:`log_rollout` writes under ``<entity>``::

    <entity>                          view coordinates (z up)                      static
    <entity>/ground                   a plate under the robot and the reference    static
    <entity>/robot/world/robot/...    the simulated robot from its qpos: meshes once, body poses
                                      per step (:mod:`srbm.viz.rerun_robot`)
    <entity>/robot/world/com_trace    the robot's CoM path                         static
    <entity>/robot/world/com          the robot's CoM                              on the timeline
    <entity>/robot/world/feet         its feet, in the foot's colour while loaded  on the timeline
    <entity>/reference                Transform3D: ``side_offset`` m to the robot's left  static
    <entity>/reference/...            the SRBM reference over the episode
                                      (:func:`srbm.viz.rerun_trajectory.log_trajectory`: the SRBM
                                      layer, GRF plots, and the full robot when it carries qpos)
    <entity>/plots/<plot>/<series>    per-step time series (reward terms, tracking)  on the timeline
    <entity>/summary                  a text document (e.g. the summary.json)      static

Both commands hand over the same :class:`RobotRollout`; the camera follows the pelvis.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from srbm.trajectory import Trajectory
from srbm.viz.rerun_robot import RobotScene, robot_scene
from srbm.viz.rerun_trajectory import (FOOT_COLORS, ROBOT_LAYER, log_trajectory, viewer_blueprint,
                                       write_recording)

ROBOT_COLOR = (70, 90, 120)        # the robot's CoM and CoM trace
REFERENCE_COLOR = (230, 140, 30)   # the reference's series in the plots
UNLOADED_FOOT_COLOR = (200, 200, 200)
LOADED_FOOT_FORCE_N = 20.0
REFERENCE_RATE_HZ = 200.0


@dataclass
class RobotRollout:
    """One episode of a simulated robot, per step: what :func:`log_rollout` draws.

    ``series`` maps a plot name to its named series (each ``(T,)``, at ``t``); ``reference``
    is the SRBM reference over the episode (:func:`reference_over`), drawn beside the robot.
    """
    t: np.ndarray                         # (T,) s
    qpos: np.ndarray                      # (T, nq)
    com: np.ndarray | None = None         # (T, 3)
    foot_pos: np.ndarray | None = None    # (T, 2, 3)
    foot_force: np.ndarray | None = None  # (T, 2) normal force, or (T, 2, 3)
    reference: Trajectory | None = None
    series: Mapping[str, Mapping[str, np.ndarray]] = field(default_factory=dict)
    summary: str | None = None

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=float)
        self.qpos = np.asarray(self.qpos, dtype=float)
        if self.t.ndim != 1 or self.qpos.ndim != 2 or len(self.qpos) != len(self.t):
            raise ValueError(f"a rollout needs t (T,) and qpos (T, nq); got {self.t.shape} and "
                             f"{self.qpos.shape}")


def mode_runs(mode_index, names=None) -> tuple[np.ndarray, list[str]]:
    """Samples' mode indices as a running count of modes (one per run of equal indices) and the
    name of each run (``names[index]``, else "mode <index>")."""
    mode = np.asarray(mode_index, int)
    running = np.concatenate([[0], np.cumsum(mode[1:] != mode[:-1])])
    names = list(names or [])
    firsts = mode[np.r_[0, np.flatnonzero(np.diff(running)) + 1]]
    return running, [names[m] if 0 <= m < len(names) else f"mode {m}" for m in firsts]


def reference_over(reference, duration: float, rate_hz: float = REFERENCE_RATE_HZ) -> Trajectory:
    """A looped reference (``.at(t)``, ``.traj``, ``.mass``, ``.inertia``; e.g.
    :class:`srbm.looped_reference.LoopedReference`) from 0 to ``duration`` as a :class:`Trajectory`
    sampled at ``rate_hz``; mode indices count up through the loops."""
    duration = max(float(duration), 1.0 / rate_hz)
    t = np.linspace(0.0, duration, max(int(round(duration * rate_hz)) + 1, 2))
    s = reference.at(t)
    running, modes = mode_runs(s["mode_index"], getattr(getattr(reference, "traj", None), "modes", None))
    extra = {}
    if "qpos" in s:  # a reference that carries the full robot draws it too
        qpos = np.asarray(s["qpos"], dtype=float)
        extra = {"qpos": qpos, "qvel": np.asarray(s.get("qvel", np.zeros_like(qpos)), dtype=float),
                 "qpos_quat": getattr(getattr(reference, "traj", None), "qpos_quat", None)}
    return Trajectory(t=t, p=s["p"], q=s["q"], v=s["v"], w=s["w"],
                      contact=np.asarray(s["contact"], bool), foot_pos=s["foot_pos"],
                      foot_force=s["foot_force"], mode_index=running, modes=modes,
                      mass=float(reference.mass), inertia=np.asarray(reference.inertia),
                      meta={"reference": True}, **extra)


def _ground(rec, entity: str, roll: RobotRollout, side_offset: float) -> None:
    xy = [(roll.qpos[:, :3] if roll.com is None else np.asarray(roll.com))[:, :2]]
    if roll.reference is not None:
        xy.append(roll.reference.p[:, :2] + [0.0, side_offset])
    xy = np.concatenate(xy)
    low, high = xy.min(0) - 0.8, xy.max(0) + 0.8
    rec.log(f"{entity}/ground", rr.Boxes3D(centers=[[*(low + high) / 2, -0.006]],
                                           half_sizes=[[*(high - low) / 2, 0.004]],
                                           colors=[(200, 200, 190, 90)], fill_mode="Solid"),
            static=True)


def _robot_markers(rec, world: str, roll: RobotRollout, timeline: str) -> None:
    """CoM trace and CoM point, feet coloured while loaded (what the meshes do not show)."""
    index = rr.TimeColumn(timeline, duration=roll.t)
    n = len(roll.t)
    if roll.com is not None:
        com = np.asarray(roll.com, dtype=float)
        rec.log(f"{world}/com_trace", rr.LineStrips3D([com], radii=0.006, colors=[ROBOT_COLOR]),
                static=True)
        rec.send_columns(f"{world}/com", indexes=[index],
                         columns=rr.Points3D.columns(positions=com, colors=np.tile(
                             np.array([*ROBOT_COLOR, 255], np.uint8), (n, 1)),
                             radii=np.full(n, 0.03)))
    if roll.foot_pos is not None:
        force = np.zeros((n, 2)) if roll.foot_force is None else np.asarray(roll.foot_force)
        normal = force[..., 2] if force.ndim == 3 else force
        loaded = normal > LOADED_FOOT_FORCE_N
        colors = np.array([[*(FOOT_COLORS[f] if loaded[k, f] else UNLOADED_FOOT_COLOR), 255]
                           for k in range(n) for f in range(2)], np.uint8)
        rec.send_columns(f"{world}/feet", indexes=[index],
                         columns=rr.Points3D.columns(
                             positions=np.asarray(roll.foot_pos).reshape(n * 2, 3),
                             colors=colors, radii=np.full(n * 2, 0.03)).partition([2] * n))


def _series(rec, entity: str, roll: RobotRollout, timeline: str) -> None:
    index = rr.TimeColumn(timeline, duration=roll.t)
    for plot, named in roll.series.items():
        for name, values in named.items():
            path = f"{entity}/plots/{plot}/{name}"
            color = (REFERENCE_COLOR if name == "reference" else ROBOT_COLOR
                     if name == "robot" else None)
            style = rr.SeriesLines(names=[name], colors=[color]) if color else rr.SeriesLines(
                names=[name])
            rec.log(path, style, static=True)
            rec.send_columns(path, indexes=[index],
                             columns=rr.Scalars.columns(scalars=np.asarray(values, float)))


def log_rollout(rec: rr.RecordingStream, robot, roll: RobotRollout, entity: str = "rollout",
                side_offset: float = 1.0, timeline: str = "time") -> None:
    """Log ``roll`` under ``entity`` (layout in the module docstring). ``robot`` is a
    :class:`~srbm.viz.rerun_robot.RobotScene`, an ``MjModel`` or an MJCF path (the simulated
    model: the one that produced ``roll.qpos``)."""
    entity = entity.strip("/")
    scene = robot if isinstance(robot, RobotScene) else robot_scene(robot)
    world = f"{entity}/robot/world"
    rec.log(entity, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    _ground(rec, entity, roll, side_offset)
    scene.log(rec, f"{world}/{ROBOT_LAYER}", roll.t, roll.qpos, timeline)
    _robot_markers(rec, world, roll, timeline)
    if roll.reference is not None:
        rec.log(f"{entity}/reference", rr.Transform3D(translation=[0.0, side_offset, 0.0]),
                static=True)
        log_trajectory(rec, roll.reference, entity=f"{entity}/reference", timeline=timeline,
                       ground=False, label="reference", robot=scene)
    _series(rec, entity, roll, timeline)
    if roll.summary:
        rec.log(f"{entity}/summary", rr.TextDocument(roll.summary, media_type="text/markdown"),
                static=True)


def rollout_blueprint(roll: RobotRollout | None = None, entity: str = "rollout",
                      side_offset: float = 1.0, plot_titles: Mapping[str, str] | None = None,
                      timeline: str = "time", robot=None) -> rrb.Blueprint:
    """The 3-D view (the camera follows the pelvis, from behind-right) beside one time-series
    view per plot (``plot_titles``: plot name -> title; default: the rollout's plot names)."""
    entity = entity.strip("/")
    titles = dict(plot_titles) if plot_titles is not None else {
        name: name.replace("_", " ") for name in (roll.series if roll is not None else {})}
    eye = None
    if roll is not None and len(roll.t):
        scene = robot if isinstance(robot, RobotScene) else None
        pelvis = _pelvis_name(scene)
        start = roll.qpos[0, :3] if roll.com is None else np.asarray(roll.com)[0]
        target = np.array([start[0], start[1] + 0.5 * side_offset, 0.6])
        eye = rrb.EyeControls3D(kind="Orbital", position=target + np.array([-1.6, -3.4, 1.0]),
                                look_target=target, eye_up=(0.0, 0.0, 1.0),
                                tracking_entity=f"{entity}/robot/world/{ROBOT_LAYER}/{pelvis}"
                                if pelvis else None)
    view3d = rrb.Spatial3DView(
        origin=entity, name=f"robot and its SRBM reference ({side_offset:g} m to its left)",
        background=(245, 245, 240), line_grid=rrb.LineGrid3D(visible=True, spacing=0.25),
        eye_controls=eye)
    plots = [rrb.TimeSeriesView(origin=f"{entity}/plots/{name}", name=title,
                                plot_legend=rrb.PlotLegend("RightTop"))
             for name, title in titles.items()]
    layout = rrb.Horizontal(view3d, rrb.Vertical(*plots), column_shares=[3, 2]) if plots else view3d
    return viewer_blueprint(layout, timeline)


def _pelvis_name(scene: RobotScene | None) -> str | None:
    """The entity name of the robot's root body (the first body below the world)."""
    if scene is None or not scene.bodies:
        return None
    return scene.body_names[min(scene.bodies)]


def record_rollout(path: str | os.PathLike, robot, roll: RobotRollout, entity: str = "rollout",
                   side_offset: float = 1.0, plot_titles: Mapping[str, str] | None = None,
                   recording_id: str | None = None, application_id: str = "srbm",
                   title: str | None = None) -> Path | None:
    """Write one rollout, with its blueprint, to a new ``.rrd`` (temp file, then renamed)."""
    scene = robot if isinstance(robot, RobotScene) else robot_scene(robot)
    return write_recording(path, lambda rec: log_rollout(rec, scene, roll, entity, side_offset),
                           rollout_blueprint(roll, entity, side_offset, plot_titles, robot=scene),
                           recording_id=recording_id or f"{entity}-{uuid.uuid4()}",
                           application_id=application_id, title=title)


def series_over(names: Sequence[str], rows: Sequence[Mapping[str, float]]) -> dict[str, np.ndarray]:
    """Per-step dicts ``{name: value}`` as one array per name (a missing value is 0)."""
    return {name: np.array([float(row.get(name, 0.0)) for row in rows]) for name in names}
