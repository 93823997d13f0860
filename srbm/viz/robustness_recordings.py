"""The Rerun recording of a robustness scenario (``task=robustness``): one episode of robot 0 per
variant, drawn like an evaluation rollout (:mod:`srbm.viz.rollout_recordings`) plus what the
scenario does to it.

* ``robustness/push``: the push on the pelvis, an arrow into the pelvis along the force, 1 m per
  ``PUSH_ARROW_N`` newtons, shown at the steps where it acts;
* ``robustness/terrain``: the height-field floor around the path, as a mesh (when the scenario
  has one);
* the reference is the one the robot tracked at each step (the env's, with its switches when the
  commanded speed changes), and the plots gain the speed asked for.
"""

from __future__ import annotations

import uuid
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from srbm.trajectory import Trajectory
from srbm.viz.rerun_robot import robot_scene
from srbm.viz.rerun_rollout import log_rollout, mode_runs, rollout_blueprint
from srbm.viz.rerun_trajectory import write_recording
from srbm.viz.rollout_recordings import EVAL_PLOT_TITLES, eval_rollout

PUSH_ARROW_N = 250.0
PUSH_COLOR = (220, 60, 40)
TERRAIN_MARGIN = 1.0      # m of terrain drawn around the CoM path


def tracked_reference(r: dict[str, Any]) -> Trajectory:
    """The reference as the robot tracked it, step by step (from the rollout's ``ref_*``)."""
    t = np.asarray(r["t"], float)
    keep = np.r_[True, np.diff(t) > 0]          # the reset frame and the first step share no time
    running, modes = mode_runs(r["ref_mode"], getattr(r["reference"].traj, "modes", None))
    return Trajectory(t=t[keep], p=r["ref_p"][keep], q=r["ref_q"][keep], v=r["ref_v"][keep], w=r["ref_w"][keep],
                      contact=np.asarray(r["ref_contact"], bool)[keep], foot_pos=r["ref_foot_pos"][keep],
                      foot_force=r["ref_foot_force"][keep], mode_index=running[keep], modes=modes,
                      mass=float(r["reference"].mass), inertia=np.asarray(r["reference"].inertia),
                      meta={"reference": True, "tracked": True})


def _log_push(rec: rr.RecordingStream, r: dict[str, Any], entity: str) -> None:
    force = np.asarray(r["push_force"], float)
    on = np.linalg.norm(force, axis=1) > 1e-9
    if not on.any():
        return
    vectors = force[on] / PUSH_ARROW_N
    origins = np.asarray(r["pelvis_pos"], float)[on] - vectors
    lengths = on.astype(int)
    rec.send_columns(f"{entity}/push", indexes=[rr.TimeColumn("time", duration=np.asarray(r["t"], float))],
                     columns=rr.Arrows3D.columns(origins=np.repeat(origins, 1, axis=0), vectors=vectors,
                                                 colors=np.tile(np.array([*PUSH_COLOR, 255], np.uint8),
                                                                (len(vectors), 1)),
                                                 radii=np.full(len(vectors), 0.02)).partition(lengths))


def _log_terrain(rec: rr.RecordingStream, r: dict[str, Any], entity: str) -> None:
    if r.get("terrain") is None:
        return
    terrain, heights, x0 = r["terrain"]                   # x0: the terrain frame's origin in the world
    com = np.asarray(r["com"], float)
    xs, ys = terrain.x + x0, terrain.y
    cols = np.flatnonzero((xs >= com[:, 0].min() - TERRAIN_MARGIN) & (xs <= com[:, 0].max() + TERRAIN_MARGIN))
    rows = np.flatnonzero((ys >= com[:, 1].min() - TERRAIN_MARGIN) & (ys <= com[:, 1].max() + TERRAIN_MARGIN))
    if cols.size < 2 or rows.size < 2:
        return
    gx, gy = np.meshgrid(xs[cols], ys[rows])
    gz = heights[np.ix_(rows, cols)]
    vertices = np.stack([gx, gy, gz], axis=-1).reshape(-1, 3)
    nc = cols.size
    a = (np.arange(rows.size - 1)[:, None] * nc + np.arange(nc - 1)[None, :]).reshape(-1)
    triangles = np.concatenate([np.stack([a, a + 1, a + nc + 1], 1), np.stack([a, a + nc + 1, a + nc], 1)])
    shade = np.clip(0.5 + 5.0 * vertices[:, 2], 0.0, 1.0)[:, None]
    colors = (np.array([150, 140, 120]) * (1 - shade) + np.array([225, 220, 200]) * shade).astype(np.uint8)
    rec.log(f"{entity}/terrain", rr.Mesh3D(vertex_positions=vertices, triangle_indices=triangles,
                                           vertex_colors=colors), static=True)


def record_scenario_rollout(r: dict[str, Any], path: str | Path, title: str | None = None,
                            side_offset: float = 1.0) -> Path | None:
    """Write one scenario's rollout (:func:`srbm.rl.evaluate.rollout`) to a new ``.rrd``."""
    roll = eval_rollout(r)
    roll.reference = tracked_reference(r)
    roll.series = {**roll.series, "forward_speed": {**roll.series["forward_speed"],
                                                    "asked": np.asarray(r["speed_goal"], float)}}
    entity = "robustness"
    scene = robot_scene(r.get("model"))       # built once: the meshes and the pelvis the camera tracks

    def log(rec):
        log_rollout(rec, scene, roll, entity, side_offset)
        _log_push(rec, r, f"{entity}/robot/world")
        _log_terrain(rec, r, f"{entity}/robot/world")

    return write_recording(path, log, rollout_blueprint(roll, entity, side_offset, EVAL_PLOT_TITLES, robot=scene),
                           recording_id=f"robustness-{uuid.uuid4()}", application_id="srbm_robustness",
                           title=title)
