"""Rerun recordings of SRBM trajectories (rerun-sdk 0.41).

Layout of what :func:`log_trajectory` writes under ``<entity>`` (``"maneuver"`` by default)::

    <entity>/world                  view coordinates (z up)                     static
    <entity>/world/ground           a translucent ground plate                  static
    <entity>/world/srbm             the SRBM layer (hide it in the viewer to see Cassie alone):
    <entity>/world/srbm/body        Transform3D (CoM, orientation) + body axes  on the timeline
    <entity>/world/srbm/body/torso  a 0.3 x 0.25 x 0.4 m box                    static
    <entity>/world/srbm/com_trace   the whole CoM path                          static
    <entity>/world/srbm/footsteps   one point per footstep, left blue / right red  static
    <entity>/world/srbm/feet        both feet (pale while swinging)             on the timeline
    <entity>/world/srbm/legs        CoM-to-foot lines                           on the timeline
    <entity>/world/srbm/grf         GRF arrows of the feet in contact           on the timeline
    <entity>/world/robot/...        the full robot, only when the trajectory carries ``qpos``:
                                    meshes once, body poses on the timeline
                                    (layout in :mod:`srbm.viz.rerun_robot`)
    <entity>/grf/<foot>/<x|y|z>     GRF components [N] at every knot            on the timeline
    <entity>/grf/<foot>/contact     contact flag scaled to the peak force       on the timeline
    <entity>/phase/mode_index       index of the hybrid mode (steps at transitions)
    <entity>/phase/events           a text event at the start of every mode

A library (:func:`log_library`) puts each entry under ``<root>/<label>`` as above, except that
the robots of all entries that carry ``qpos`` share one set of meshes, ``<root>/robot/<mesh>``,
drawn once per entry (``InstancePoses3D``), so that the file holds the meshes once.

Everything on the timeline is sent with ``rec.send_columns`` in one call per entity. The pose,
feet, arrows and robot are resampled (``Trajectory.sample``) at ``playback_rate_hz`` so playback
is smooth (the robot at its knots when ``sample`` gives no ``qpos``); at a time stored twice
(a mode boundary) the later mode wins, as in ``sample``. The time series keep both copies of a
boundary knot at the same time; with the plot's aggregation turned off (``_series_style``)
Rerun draws that as a vertical step (with its default aggregation the two values are averaged
into a ramp over the neighbouring knot intervals).
"""

from __future__ import annotations

import os
import re
import sys
import uuid
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from srbm.rotations import xyzw as quaternion_xyzw  # Rerun wants scalar last
from srbm.trajectory import Trajectory
from srbm.viz.plots import contact_runs, label_colors
from srbm.viz.rerun_robot import robot_scene_or_none

FOOT_NAMES = ("left", "right")
FOOT_COLORS = ((40, 110, 230), (220, 50, 40))  # left blue, right red
AXIS_NAMES = ("x", "y", "z")
AXIS_COLORS = ((230, 120, 20), (30, 160, 110), (120, 90, 200))
TORSO_HALF_SIZES = (0.15, 0.125, 0.2)  # a 0.3 x 0.25 x 0.4 m torso, body frame
TORSO_COLOR = (150, 150, 160)
CONTACT_SERIES_COLOR = (170, 170, 170)
BODY_AXIS_LENGTH = 0.3
ROBOT_TOP_ABOVE_COM = 0.3  # m, for the camera framing
ARROW_LENGTH_PER_BODY_WEIGHT = 0.3  # metres of arrow for a force of m*g
DEFAULT_PLAYBACK_RATE_HZ = 100.0
LIBRARY_ROOT = "library"
SRBM_LAYER = "srbm"      # <world>/srbm: box, CoM trace, footsteps, feet, legs, GRF arrows
ROBOT_LAYER = "robot"    # <world>/robot: the full robot's meshes (srbm.viz.rerun_robot)


# ---------------------------------------------------------------------------- small helpers
def last_copy_of_each_time(t: np.ndarray) -> np.ndarray:
    """Indices that keep only the last knot of each run of equal times (later mode wins)."""
    t = np.asarray(t, dtype=float)
    keep = np.append(t[1:] != t[:-1], True)
    return np.flatnonzero(keep)


def playback_times(traj: Trajectory, rate_hz: float | None) -> np.ndarray:
    """Distinct knot times, plus a uniform grid at ``rate_hz`` (None: the knots only)."""
    knots = traj.t[last_copy_of_each_time(traj.t)]
    if not rate_hz:
        return knots
    grid = np.arange(traj.t[0], traj.t[-1], 1.0 / float(rate_hz))
    distance_to_knot = np.abs(grid[:, None] - knots[None, :]).min(axis=1, initial=np.inf)
    return np.union1d(knots, grid[distance_to_knot > 1e-6])  # a knot wins over a grid point


def sample_states(traj: Trajectory, times: np.ndarray) -> dict[str, np.ndarray]:
    """``Trajectory.sample`` at many times, always with a leading time axis."""
    states = traj.sample(np.asarray(times, dtype=float))
    return {name: np.asarray(value).reshape(len(times), *np.shape(value)[1:])
            for name, value in states.items()}


def footstep_locations(traj: Trajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One point per footstep: each unbroken run of contact of one foot.

    Returns ``(positions (N,3), foot (N,) 0=left/1=right, start_time (N,))`` in time order.
    A foot that stays planted through several modes (e.g. double stance, then single stance)
    counts once; the position is the mean foot position over the run.
    """
    positions, feet, starts = [], [], []
    for foot in range(2):
        for first, stop in contact_runs(traj, foot):
            positions.append(traj.foot_pos[first:stop, foot].mean(axis=0))
            feet.append(foot)
            starts.append(traj.t[first])
    order = np.argsort(starts, kind="stable")
    return (np.asarray(positions, dtype=float).reshape(-1, 3)[order],
            np.asarray(feet, dtype=int)[order], np.asarray(starts, dtype=float)[order])


def default_force_scale(traj: Trajectory) -> float:
    """Arrow metres per newton: the body weight draws as ``ARROW_LENGTH_PER_BODY_WEIGHT``."""
    return ARROW_LENGTH_PER_BODY_WEIGHT / (traj.mass * traj.gravity)


def entity_name(label: str) -> str:
    """A label made safe as one entity-path part (letters, digits, ``_ . -``)."""
    name = re.sub(r"[^A-Za-z0-9_.\-]+", "_", str(label)).strip("_")
    return name or "unnamed"


def trajectory_colors(count: int, colormap: str = "viridis") -> list[tuple[int, int, int]]:
    """``count`` distinct RGB colours in label order, the same as the matplotlib library plot."""
    return [tuple(round(255 * c) for c in rgba[:3]) for rgba in label_colors(count, colormap)]


def _rgba(color: Sequence[int], whiten: float = 0.0) -> tuple[int, int, int, int]:
    """Opaque RGBA, mixed with white by ``whiten`` (0..1); Rerun draws lines and points opaque."""
    mixed = [round((1 - whiten) * c + whiten * 255) for c in color[:3]]
    return (*mixed, 255)


# ---------------------------------------------------------------------------- static parts
def _log_static_scene(rec: rr.RecordingStream, traj: Trajectory, world: str,
                      color: Sequence[int] | None, ground: bool) -> None:
    """Up axis, ground plate (if ``ground``); the SRBM layer's torso box, body axes, CoM trace
    and footsteps."""
    rec.log(world, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    if ground:
        _log_ground_plate(rec, [traj], f"{world}/ground")
    layer = f"{world}/{SRBM_LAYER}"
    rec.log(f"{layer}/body", rr.TransformAxes3D(BODY_AXIS_LENGTH), static=True)
    rec.log(f"{layer}/body/torso",
            rr.Boxes3D(half_sizes=[TORSO_HALF_SIZES], colors=[color or TORSO_COLOR],
                       fill_mode="TransparentFillMajorWireframe"), static=True)
    rec.log(f"{layer}/com_trace",
            rr.LineStrips3D([traj.p], radii=0.006, colors=[color or (60, 60, 60)]), static=True)
    positions, feet, _ = footstep_locations(traj)
    labels = _footstep_labels(feet)
    rec.log(f"{layer}/footsteps",
            rr.Points3D(positions, radii=0.035, colors=[FOOT_COLORS[f] for f in feet],
                        labels=labels, show_labels=False), static=True)


def _footstep_labels(feet: np.ndarray) -> list[str]:
    """``L1, R1, L2, ...``: foot letter and the running count of that foot's steps."""
    counts = [0, 0]
    labels = []
    for foot in feet:
        counts[foot] += 1
        labels.append(f"{'LR'[foot]}{counts[foot]}")
    return labels


def _log_ground_plate(rec: rr.RecordingStream, trajectories: Sequence[Trajectory], path: str,
                      margin: float = 0.6) -> None:
    """A thin translucent plate just below z = 0 under all of the given maneuvers."""
    xy = np.concatenate([np.concatenate([tr.p[:, :2], tr.foot_pos[:, :, :2].reshape(-1, 2)])
                         for tr in trajectories])
    low, high = xy.min(axis=0) - margin, xy.max(axis=0) + margin
    centre = np.append((low + high) / 2, -0.006)
    half = np.append((high - low) / 2, 0.004)
    rec.log(path, rr.Boxes3D(centers=[centre], half_sizes=[half], colors=[(200, 200, 190, 90)],
                             fill_mode="Solid"), static=True)


# ---------------------------------------------------------------------------- timed parts
def _send_body_pose(rec, layer, index, states) -> None:
    rec.send_columns(f"{layer}/body", indexes=[index],
                     columns=rr.Transform3D.columns(translation=states["p"],
                                                    quaternion=quaternion_xyzw(states["q"])))


def _foot_colors(contact: np.ndarray, whiten_planted: float,
                 whiten_swinging: float) -> np.ndarray:
    """(2n, 4) colours for (left, right, left, right, ...) by contact, mixed with white."""
    return np.array([_rgba(FOOT_COLORS[i % 2], whiten_planted if planted else whiten_swinging)
                     for i, planted in enumerate(contact)], dtype=np.uint8).reshape(-1, 4)


def _send_feet_and_legs(rec, layer, index, states) -> None:
    """Both feet at every playback time (pale while swinging) and pale CoM-to-foot lines
    (paler than the GRF arrows, which often point along them)."""
    n = len(states["p"])
    feet = states["foot_pos"].reshape(n * 2, 3)
    contact = states["contact"].reshape(n * 2)
    two_per_time = [2] * n
    points = rr.Points3D.columns(positions=feet, colors=_foot_colors(contact, 0.0, 0.6),
                                 radii=np.full(n * 2, 0.025))
    rec.send_columns(f"{layer}/feet", indexes=[index], columns=points.partition(two_per_time))
    strips = np.stack([np.repeat(states["p"], 2, axis=0), feet], axis=1)  # (2n, 2, 3)
    legs = rr.LineStrips3D.columns(strips=strips, colors=_foot_colors(contact, 0.55, 0.75),
                                   radii=np.full(n * 2, 0.004))
    rec.send_columns(f"{layer}/legs", indexes=[index], columns=legs.partition(two_per_time))


def _send_grf_arrows(rec, layer, index, states, force_scale: float) -> None:
    """An arrow from every foot in contact along its force; an empty batch when none is."""
    contact = states["contact"]
    per_time = contact.sum(axis=1).astype(int)
    origins = states["foot_pos"][contact].reshape(-1, 3)
    vectors = (states["foot_force"][contact] * force_scale).reshape(-1, 3)
    foot_of_arrow = np.nonzero(contact)[1]
    colors = np.array([_rgba(FOOT_COLORS[f]) for f in foot_of_arrow],
                      dtype=np.uint8).reshape(-1, 4)
    columns = rr.Arrows3D.columns(origins=origins, vectors=vectors, colors=colors,
                                  radii=np.full(len(origins), 0.014))
    rec.send_columns(f"{layer}/grf", indexes=[index], columns=columns.partition(per_time))


def _series_style(color: Sequence[int], width: float, name: str) -> rr.SeriesLines:
    """A named line without aggregation, so two values at one (boundary) time draw as a step."""
    return rr.SeriesLines(colors=[color], widths=[width], names=[name], aggregation_policy="Off")


def _send_grf_series(rec, entity, traj, timeline, color, label) -> None:
    """GRF x/y/z of each foot at every knot (both copies of a boundary knot are kept)."""
    index = rr.TimeColumn(timeline, duration=traj.t)
    peak = float(np.abs(traj.foot_force).max()) or 1.0
    prefix = f"{label} " if label else ""
    for foot, foot_name in enumerate(FOOT_NAMES):
        for axis, axis_name in enumerate(AXIS_NAMES):
            path = f"{entity}/grf/{foot_name}/{axis_name}"
            style = _series_style(color or AXIS_COLORS[axis], 2.0,
                                  f"{prefix}{foot_name} {axis_name}")
            rec.log(path, style, static=True)
            rec.send_columns(path, indexes=[index],
                             columns=rr.Scalars.columns(scalars=traj.foot_force[:, foot, axis]))
        path = f"{entity}/grf/{foot_name}/contact"
        rec.log(path, _series_style(CONTACT_SERIES_COLOR, 1.0, f"{prefix}{foot_name} in contact"),
                static=True)
        rec.send_columns(path, indexes=[index],
                         columns=rr.Scalars.columns(scalars=peak * traj.contact[:, foot]))


def _send_phase(rec, entity, traj, timeline, color) -> None:
    """Mode index as a step series, and a text event naming each mode at its start."""
    path = f"{entity}/phase/mode_index"
    rec.log(path, _series_style(color or (90, 90, 90), 2.0, "mode index"), static=True)
    index = rr.TimeColumn(timeline, duration=traj.t)
    rec.send_columns(path, indexes=[index],
                     columns=rr.Scalars.columns(scalars=traj.mode_index.astype(float)))
    slices = traj.mode_slices()
    starts = np.array([traj.t[s][0] for s in slices])
    texts = [f"mode {traj.mode_index[s][0]}: {_mode_name(traj, traj.mode_index[s][0])}"
             for s in slices]
    rec.send_columns(f"{entity}/phase/events", indexes=[rr.TimeColumn(timeline, duration=starts)],
                     columns=rr.TextLog.columns(text=texts))


def _mode_name(traj: Trajectory, index: int) -> str:
    return traj.modes[index] if 0 <= index < len(traj.modes) else "?"


# ---------------------------------------------------------------------------- public API
def log_trajectory(rec: rr.RecordingStream, traj: Trajectory, entity: str = "maneuver",
                   timeline: str = "time", *, force_scale: float | None = None,
                   playback_rate_hz: float | None = DEFAULT_PLAYBACK_RATE_HZ,
                   color: Sequence[int] | None = None, label: str | None = None,
                   ground: bool = True, robot=None) -> None:
    """Log one trajectory into an existing recording (see the module docstring for the layout).

    ``force_scale`` is arrow metres per newton (default: body weight = 0.3 m);
    ``playback_rate_hz`` resamples the pose/feet/arrows for smooth playback (None: knots only);
    ``color`` tints torso, CoM trace and time series (used by :func:`log_library`);
    ``label`` prefixes the series names; ``ground=False`` leaves out the ground plate.
    ``robot`` draws the full robot when the trajectory carries ``qpos``: a
    :class:`~srbm.viz.rerun_robot.RobotScene`, an ``MjModel`` or an MJCF path; None finds the
    model as the package does (:func:`srbm.robot_model.resolve_mjcf`); False draws none.
    """
    entity = entity.strip("/")
    world = f"{entity}/world"
    scale = default_force_scale(traj) if force_scale is None else float(force_scale)
    _log_static_scene(rec, traj, world, color, ground)
    times = playback_times(traj, playback_rate_hz)
    states = sample_states(traj, times)
    index = rr.TimeColumn(timeline, duration=times)
    layer = f"{world}/{SRBM_LAYER}"
    _send_body_pose(rec, layer, index, states)
    _send_feet_and_legs(rec, layer, index, states)
    _send_grf_arrows(rec, layer, index, states, scale)
    _send_grf_series(rec, entity, traj, timeline, color, label)
    _send_phase(rec, entity, traj, timeline, color)
    if robot is not False and knot_qpos(traj) is not None:
        scene = _scene_for(robot, traj)
        if scene is not None:
            robot_times, qpos = (times, states["qpos"]) if "qpos" in states else robot_knots(traj)
            scene.log(rec, f"{world}/{ROBOT_LAYER}", robot_times, qpos, timeline)


def _scene_for(robot, traj: Trajectory):
    """The robot scene to draw ``traj``'s qpos with, or None (said on stderr) when the model
    was looked up (``robot=None``) and is missing or does not fit; a model the caller gave
    must fit (a wrong qpos is then a one-line ValueError)."""
    if robot is None and (traj.meta or {}).get("robot"):      # the robot the trajectory was retargeted to
        from srbm.errors import ConfigError
        from srbm.robot_model import default_robot_model

        try:
            scene = robot_scene_or_none(default_robot_model(str(traj.meta["robot"])))
        except ConfigError as exc:                            # a robot this checkout does not describe
            print(f"srbm: the recording shows no robot: {exc}", file=sys.stderr)
            return None
    else:
        scene = robot_scene_or_none(robot)
    width = knot_qpos(traj).shape[1]
    if robot is None and scene is not None and scene.nq != width:
        print(f"srbm: the recording shows no robot: the trajectory's qpos has {width} entries, "
              f"the model found has nq = {scene.nq} (pass robot=PATH)", file=sys.stderr)
        return None
    return scene


def knot_qpos(traj: Trajectory) -> np.ndarray | None:
    """The trajectory's full-body configurations (K, nq), or None when it carries none."""
    qpos = getattr(traj, "qpos", None)
    return None if qpos is None else np.asarray(qpos, dtype=float)


def robot_knots(traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Distinct knot times and their qpos (the later mode's copy at a boundary)."""
    keep = last_copy_of_each_time(traj.t)
    return traj.t[keep], knot_qpos(traj)[keep]


def robot_qpos_at(traj: Trajectory, times: np.ndarray) -> np.ndarray:
    """qpos at ``times``, held at the ends: ``Trajectory.sample`` when it gives qpos, else the
    last knot at or before each time."""
    clipped = np.clip(np.asarray(times, dtype=float), traj.t[0], traj.t[-1])
    sampled = sample_states(traj, clipped)
    if "qpos" in sampled:
        return sampled["qpos"]
    knot_t, qpos = robot_knots(traj)
    return qpos[np.clip(np.searchsorted(knot_t, clipped, side="right") - 1, 0, len(knot_t) - 1)]


def _log_library_robots(rec, trajectories: Sequence[Trajectory], path: str, timeline: str,
                        rate_hz: float | None, robot) -> None:
    """One set of meshes at ``path``, drawn at every entry's pose (entries with qpos only)."""
    with_qpos = [tr for tr in trajectories if knot_qpos(tr) is not None]
    if robot is False or not with_qpos:
        return
    scene = _scene_for(robot, with_qpos[0])
    if scene is None:
        return
    times = np.unique(np.concatenate([playback_times(tr, rate_hz) for tr in with_qpos]))
    if rate_hz:  # one shared grid, not the union of every entry's own grid
        grid = np.arange(times[0], times[-1], 1.0 / float(rate_hz))
        times = np.union1d(grid, times[-1:])
    scene.log_instances(rec, path, times, [robot_qpos_at(tr, times) for tr in with_qpos],
                        timeline)


def log_library(rec: rr.RecordingStream, trajectories: Sequence[Trajectory],
                labels: Sequence[str], timeline: str = "time", *,
                root: str = LIBRARY_ROOT, colormap: str = "viridis", robot=None,
                **log_kwargs) -> list[str]:
    """Log several trajectories, each under ``<root>/<label>``, on one shared timeline.

    Each entry gets its own colour (``colormap`` in label order). Entries that carry ``qpos``
    share one robot, ``<root>/robot`` (``robot`` as in :func:`log_trajectory`), drawn at each
    entry's pose. Returns the entity paths.
    """
    if len(trajectories) != len(labels):
        raise ValueError(f"{len(trajectories)} trajectories but {len(labels)} labels")
    names = [entity_name(label) for label in labels]
    if len(set(names)) != len(names):
        raise ValueError(f"labels are not distinct as entity names: {names}")
    rec.log(root, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    if trajectories:
        _log_ground_plate(rec, trajectories, f"{root}/ground")  # one plate, not one per entry
    entities = []
    for traj, label, name, color in zip(trajectories, labels, names,
                                        trajectory_colors(len(names), colormap)):
        entity = f"{root}/{name}"
        log_trajectory(rec, traj, entity, timeline, color=color, label=str(label), ground=False,
                       robot=False, **log_kwargs)
        entities.append(entity)
    _log_library_robots(rec, trajectories, f"{root}/{ROBOT_LAYER}", timeline,
                        log_kwargs.get("playback_rate_hz", DEFAULT_PLAYBACK_RATE_HZ), robot)
    return entities


def trajectory_blueprint(traj: Trajectory | None = None, entity: str = "maneuver",
                         timeline: str = "time") -> rrb.Blueprint:
    """3-D view on the left, GRF of each foot and the mode index on the right, timeline below."""
    entity = entity.strip("/")
    plots = rrb.Vertical(
        rrb.TimeSeriesView(origin=f"{entity}/grf/left", name="GRF left foot [N]",
                           plot_legend=rrb.PlotLegend("RightTop")),
        rrb.TimeSeriesView(origin=f"{entity}/grf/right", name="GRF right foot [N]",
                           plot_legend=rrb.PlotLegend("RightTop")),
        rrb.TimeSeriesView(origin=f"{entity}/phase", name="hybrid mode",
                           plot_legend=rrb.PlotLegend(visible=False)),
        row_shares=[2, 2, 1])
    view3d = _spatial_view(f"{entity}/world", [traj] if traj is not None else [])
    return viewer_blueprint(rrb.Horizontal(view3d, plots, column_shares=[3, 2]), timeline)


def library_blueprint(trajectories: Sequence[Trajectory], labels: Sequence[str],
                      timeline: str = "time", root: str = LIBRARY_ROOT) -> rrb.Blueprint:
    """3-D view of all entries beside the vertical GRF of every entry, per foot."""
    names = [entity_name(label) for label in labels]
    vertical_force_views = [
        rrb.TimeSeriesView(origin=root, name=f"vertical GRF {foot} foot [N]",
                           contents=[f"+ {root}/{name}/grf/{foot}/z" for name in names],
                           plot_legend=rrb.PlotLegend("RightTop"))
        for foot in FOOT_NAMES]
    view3d = _spatial_view(root, list(trajectories))
    return viewer_blueprint(rrb.Horizontal(view3d, rrb.Vertical(*vertical_force_views),
                                     column_shares=[3, 2]), timeline)


def _spatial_view(origin: str, trajectories: Sequence[Trajectory]) -> rrb.Spatial3DView:
    return rrb.Spatial3DView(origin=origin, name="3-D", background=(245, 245, 240),
                             line_grid=rrb.LineGrid3D(visible=True, spacing=0.25),
                             eye_controls=_eye_for(trajectories))


def _eye_for(trajectories: Sequence[Trajectory]) -> rrb.EyeControls3D | None:
    """An orbit camera behind-left of and above the maneuver, far enough to see all of it
    (the robot's pelvis and torso reach about ``ROBOT_TOP_ABOVE_COM`` above the CoM)."""
    if not trajectories:
        return None
    points = np.concatenate([np.concatenate([tr.p + [0.0, 0.0, ROBOT_TOP_ABOVE_COM],
                                             tr.foot_pos.reshape(-1, 3)])
                             for tr in trajectories])
    low, high = points.min(axis=0), points.max(axis=0)
    target = (low + high) / 2
    target[2] = 0.45 * high[2]
    size = max(float(np.linalg.norm(high[:2] - low[:2])), float(high[2]), 1.2)
    direction = np.array([-0.55, -1.0, 0.45])
    position = target + direction / np.linalg.norm(direction) * (0.8 * size + 1.0)
    return rrb.EyeControls3D(kind="Orbital", position=position, look_target=target,
                             eye_up=(0.0, 0.0, 1.0))


def viewer_blueprint(layout, timeline: str) -> rrb.Blueprint:
    """``layout`` with the side panels collapsed and the timeline playing in a loop."""
    return rrb.Blueprint(layout, rrb.BlueprintPanel(state="collapsed"),
                         rrb.SelectionPanel(state="collapsed"),
                         rrb.TimePanel(state="expanded", timeline=timeline, play_state="Playing",
                                       loop_mode="All"))


def record_trajectory(traj: Trajectory, path: str | os.PathLike, recording_id: str | None = None,
                      application_id: str = "srbm", title: str | None = None,
                      **log_kwargs) -> Path:
    """Write one trajectory, with its blueprint, to a new ``.rrd`` file and return its path.

    The recording id is ``recording_id`` or a fresh UUID (jobs started by multiprocessing would
    otherwise share Rerun's default id). ``title`` (default: ``meta["maneuver"]``) is the name
    the viewer shows. Extra keywords go to :func:`log_trajectory`.
    """
    title = title if title is not None else traj.meta.get("maneuver")

    def log(rec: rr.RecordingStream) -> None:
        log_trajectory(rec, traj, **log_kwargs)

    timeline = log_kwargs.get("timeline", "time")
    entity = log_kwargs.get("entity", "maneuver")
    return write_recording(path, log, trajectory_blueprint(traj, entity, timeline),
                   recording_id, application_id, title)


def record_library(trajectories: Sequence[Trajectory], labels: Sequence[str],
                   path: str | os.PathLike, recording_id: str | None = None,
                   application_id: str = "srbm", title: str | None = None,
                   **log_kwargs) -> Path:
    """Like :func:`record_trajectory`, for a library of trajectories (:func:`log_library`)."""
    def log(rec: rr.RecordingStream) -> None:
        log_library(rec, trajectories, labels, **log_kwargs)

    timeline = log_kwargs.get("timeline", "time")
    root = log_kwargs.get("root", LIBRARY_ROOT)
    return write_recording(path, log, library_blueprint(trajectories, labels, timeline, root),
                   recording_id, application_id, title)


def switched_off(rec: rr.RecordingStream, name: str) -> bool:
    """Whether Rerun is switched off for ``rec`` (``RERUN=off``, Rerun's documented switch); says
    so once, naming the file that is not written."""
    if rec.is_enabled():
        return False
    print(f"srbm: Rerun is switched off (RERUN={os.environ.get('RERUN', '')}); {name} not written", file=sys.stderr)
    return True


def write_recording(path, log, blueprint, recording_id=None, application_id="srbm", title=None) -> Path | None:
    """A new recording at ``path``: ``log(rec)`` fills it, ``blueprint`` lays the viewer out.

    Saved to a temp file beside ``path`` (``save`` before logging), renamed into place at the end;
    on any error the temp file is removed and nothing appears under ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{uuid.uuid4().hex[:8]}.partial.rrd")
    rec = rr.RecordingStream(application_id, recording_id=recording_id or str(uuid.uuid4()))
    if switched_off(rec, path.name):
        return None
    try:
        rec.save(tmp)
        rec.send_blueprint(blueprint, make_active=True, make_default=True)
        if title:
            rec.send_recording_name(str(title))
        log(rec)
        rec.flush()
        rec.disconnect()
        os.replace(tmp, path)
    except BaseException:
        rec.disconnect()
        tmp.unlink(missing_ok=True)
        raise
    return path
