"""The full Cassie in Rerun recordings: meshes once, body poses from qpos, the SRBM layer kept.

Every recording is read back from its .rrd (``rerun.chunk.RrdReader``) and compared with MuJoCo
run here directly (``mj_kinematics`` on the same qpos), not with the recorder's own numbers.
The qpos is synthetic: the model's qpos0 with the pelvis carried along the SRBM CoM path and
yawed with it (no retargeting needed).
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import mujoco
import numpy as np
import pytest
from rerun.chunk import RrdReader

from srbm.looped_reference import LoopedReference
from srbm.trajectory import Trajectory
from srbm.viz import rerun_robot
from srbm.viz.rerun_rollout import RobotRollout, record_rollout, reference_over
from srbm.viz.rerun_trajectory import record_library, record_trajectory

RERUN_CLI = Path(sys.executable).parent / "rerun"
GRAVITY = 9.81
MASS = 33.3


# ---------------------------------------------------------------------------- fixtures
def spin_hop(yaw_end: float = -np.pi / 2, shift_y: float = 0.0) -> Trajectory:
    """Double stance 0-0.3 s, flight 0.3-0.6 s (ballistic, yawing), double stance 0.6-0.9 s."""
    n = 7
    t = np.concatenate([np.linspace(0.0, 0.3, n), np.linspace(0.3, 0.6, n), np.linspace(0.6, 0.9, n)])
    k = len(t)
    mode_index = np.repeat([0, 1, 2], n)
    z = np.full(k, 0.9)
    flight = mode_index == 1
    tau = t[flight] - 0.3
    z[flight] = 0.9 + 1.47 * tau - 0.5 * GRAVITY * tau**2   # back to 0.9 m at 0.3 s
    p = np.stack([0.2 * t, np.full(k, shift_y), z], axis=1)
    v = np.tile([0.2, 0.0, 0.0], (k, 1))
    v[flight, 2] = 1.47 - GRAVITY * tau
    yaw = yaw_end * np.clip((t - 0.3) / 0.3, 0.0, 1.0)
    q = np.stack([np.cos(yaw / 2), np.zeros(k), np.zeros(k), np.sin(yaw / 2)], axis=1)
    contact = np.repeat((mode_index != 1)[:, None], 2, axis=1)
    foot_pos = p[:, None, :] + np.array([[0.0, 0.12, -0.85], [0.0, -0.12, -0.85]])
    foot_pos[contact] *= [1.0, 1.0, 0.0]
    foot_force = np.where(contact[..., None], [0.0, 0.0, MASS * GRAVITY / 2], 0.0)
    return Trajectory(t=t, p=p, q=q, v=v, w=np.zeros((k, 3)),
                      contact=contact, foot_pos=foot_pos, foot_force=foot_force,
                      mode_index=mode_index, modes=["double", "flight", "double"], mass=MASS,
                      inertia=np.diag([1.0, 1.0, 0.5]), gravity=GRAVITY,
                      meta={"maneuver": "spin_hop"})


def synthetic_qpos(model, traj: Trajectory) -> np.ndarray:
    """qpos0 with the pelvis at the SRBM CoM (its slides are offsets from qpos0) and attitude."""
    qpos = np.tile(model.qpos0, (traj.num_knots, 1))
    qpos[:, 0:3] += traj.p - traj.p[0]
    qpos[:, 3:7] = traj.q
    return qpos


def with_qpos(traj: Trajectory, qpos: np.ndarray, model) -> Trajectory:
    """The trajectory carrying qpos (qvel zero; the model's quaternion blocks for ``sample``)."""
    balls = [int(model.jnt_qposadr[j]) + (3 if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE else 0)
             for j in range(model.njnt)
             if model.jnt_type[j] in (mujoco.mjtJoint.mjJNT_BALL, mujoco.mjtJoint.mjJNT_FREE)]
    return dataclasses.replace(traj, qpos=qpos, qvel=np.zeros((len(qpos), model.nv)),
                               qpos_quat=np.array(balls, dtype=int))


@pytest.fixture(scope="module")
def model(cassie_mjcf):
    return mujoco.MjModel.from_xml_path(str(cassie_mjcf))


@pytest.fixture(scope="module")
def scene(model):
    return rerun_robot.RobotScene(model)


@pytest.fixture
def spin(model) -> Trajectory:
    traj = spin_hop()
    return with_qpos(traj, synthetic_qpos(model, traj), model)


# ---------------------------------------------------------------------------- reading back
def read_rrd(path: Path) -> dict[str, list[dict]]:
    """Every chunk of the recording as ``{entity: [{"static", "time", <component>: values}]}``."""
    out: dict[str, list[dict]] = defaultdict(list)
    for chunk in RrdReader(str(path)).stream():
        batch = chunk.to_record_batch()
        row = {"static": chunk.is_static}
        if "time" in batch.schema.names:  # durations in nanoseconds
            row["time"] = batch.column("time").cast("int64").to_numpy() * 1e-9
        row.update({k: batch.column(k).to_pylist() for k in batch.schema.names if ":" in k})
        out[chunk.entity_path].append(row)
    return out


def timed(chunks: list[dict], component: str) -> tuple[np.ndarray, list]:
    """Times and values of one component over all non-static chunks of an entity, in time order."""
    times, values = [], []
    for c in chunks:
        if not c["static"] and component in c:
            times.extend(c["time"])
            values.extend(c[component])
    order = np.argsort(times, kind="stable")
    return np.asarray(times)[order], [values[i] for i in order]


def visible_mesh_geoms(model) -> list[int]:
    """Mesh geoms on moving bodies with a visible colour, read off the model here."""
    geoms = []
    for g in range(model.ngeom):
        mat = model.geom_matid[g]
        alpha = (model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g])[3]
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and model.geom_bodyid[g] > 0 and alpha > 0.05:
            geoms.append(g)
    return geoms


def quat_to_mat(q_xyzw) -> np.ndarray:
    x, y, z, w = q_xyzw
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.array([w, x, y, z], dtype=float))
    return mat.reshape(3, 3)


def kinematics(model, qpos) -> mujoco.MjData:
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    return data


def expected_qpos(traj: Trajectory, time: float) -> np.ndarray:
    """What the robot should show at ``time``: ``sample``'s qpos, else the last knot's."""
    sampled = traj.sample(time)
    if "qpos" in sampled:
        return np.asarray(sampled["qpos"])
    last = np.flatnonzero(traj.t <= time + 1e-9)[-1]
    return traj.qpos[last]


def rerun_verify(path: Path) -> None:
    out = subprocess.run([str(RERUN_CLI), "rrd", "verify", str(path)], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr


# ---------------------------------------------------------------------------- tests
def test_meshes_once_and_body_poses_from_mujoco(tmp_path, model, spin, cassie_mjcf):
    path = record_trajectory(spin, tmp_path / "spin.rrd", recording_id="cassie-test",
                             robot=cassie_mjcf)
    rerun_verify(path)
    rrd = read_rrd(path)
    root = "/maneuver/world/robot"

    # meshes: one static Mesh3D per visible mesh geom, nothing mesh-like on the timeline
    geoms = visible_mesh_geoms(model)
    mesh_entities = {e: c for e, c in rrd.items() if any("Mesh3D:vertex_positions" in x for x in c)}
    assert len(mesh_entities) == len(geoms) == 25
    for entity, chunks in mesh_entities.items():
        assert entity.startswith(root + "/") and entity.count("/") == 5
        rows = [len(c["Mesh3D:vertex_positions"]) for c in chunks if "Mesh3D:vertex_positions" in c]
        assert rows == [1] and all(c["static"] for c in chunks if "Mesh3D:vertex_positions" in c)
    logged_vertices = sum(len(c["Mesh3D:vertex_positions"][0]) for chunks in mesh_entities.values()
                          for c in chunks if "Mesh3D:vertex_positions" in c)
    assert logged_vertices == sum(int(model.mesh_vertnum[model.geom_dataid[g]]) for g in geoms)

    # body poses: at sampled frames every mesh vertex lands where MuJoCo puts it
    pelvis_t, _ = timed(rrd[f"{root}/cassie-pelvis"], "Transform3D:translation")
    assert len(pelvis_t) >= len(np.unique(spin.t))
    for frame in np.linspace(0, len(pelvis_t) - 1, 5).astype(int):
        time = pelvis_t[frame]
        data = kinematics(model, expected_qpos(spin, time))
        for g in geoms:
            body = model.body(model.geom_bodyid[g]).name
            bt, translations = timed(rrd[f"{root}/{body}"], "Transform3D:translation")
            _, quats = timed(rrd[f"{root}/{body}"], "Transform3D:quaternion")
            i = int(np.flatnonzero(np.isclose(bt, time))[0])
            assert np.allclose(translations[i][0], data.xpos[model.geom_bodyid[g]], atol=1e-5)
            entity = next(e for e in mesh_entities if e.startswith(f"{root}/{body}/"))
            static = next(c for c in rrd[entity] if "Transform3D:translation" in c)
            local_t = np.asarray(static["Transform3D:translation"][0][0])
            local_r = quat_to_mat(static["Transform3D:quaternion"][0][0])
            vertices = np.asarray(next(c for c in rrd[entity] if "Mesh3D:vertex_positions" in c)
                                  ["Mesh3D:vertex_positions"][0])[::50]
            world = (quat_to_mat(quats[i][0]) @ (local_r @ vertices.T + local_t[:, None])).T \
                + translations[i][0]
            mujoco_world = vertices @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]
            assert np.abs(world - mujoco_world).max() < 1e-4, (body, time)


def test_srbm_layer_stays_beside_the_robot(tmp_path, spin, cassie_mjcf):
    path = record_trajectory(spin, tmp_path / "spin.rrd", robot=cassie_mjcf, playback_rate_hz=None)
    rrd = read_rrd(path)
    times, translations = timed(rrd["/maneuver/world/srbm/body"], "Transform3D:translation")
    keep = np.append(spin.t[1:] != spin.t[:-1], True)
    assert np.allclose(times, spin.t[keep])
    assert np.allclose(np.concatenate(translations), spin.p[keep], atol=1e-6)
    for entity in ("/maneuver/world/srbm/body/torso", "/maneuver/world/srbm/footsteps",
                   "/maneuver/world/srbm/grf", "/maneuver/world/srbm/legs", "/maneuver/grf/left/z",
                   "/maneuver/world/ground"):
        assert entity in rrd, entity
    _, arrows = timed(rrd["/maneuver/world/srbm/grf"], "Arrows3D:vectors")
    assert [len(a) for a in arrows] == [2 if c.any() else 0 for c in spin.contact[keep]]


def test_no_qpos_no_robot_and_a_wrong_qpos_is_one_line(tmp_path, model, cassie_mjcf):
    plain = spin_hop()
    rrd = read_rrd(record_trajectory(plain, tmp_path / "plain.rrd", robot=cassie_mjcf))
    assert not any("/world/robot" in e for e in rrd) and "/maneuver/world/srbm/body" in rrd
    wrong = dataclasses.replace(spin_hop(), qpos=np.zeros((21, model.nq - 1)), qvel=np.zeros((21, model.nv)))
    with pytest.raises(ValueError, match=rf"needs \(T, {model.nq}\)") as err:
        record_trajectory(wrong, tmp_path / "wrong.rrd", robot=cassie_mjcf, playback_rate_hz=None)
    assert "\n" not in str(err.value)
    assert not (tmp_path / "wrong.rrd").exists()


def test_library_holds_one_mesh_set_for_all_entries(tmp_path, model, scene):
    entries = []
    for shift in (0.0, 1.5):
        traj = spin_hop(shift_y=shift)
        qpos = synthetic_qpos(model, traj)
        qpos[:, 1] += shift
        entries.append(with_qpos(traj, qpos, model))
    path = record_library(entries, ["a", "b"], tmp_path / "lib.rrd", robot=scene)
    rerun_verify(path)
    rrd = read_rrd(path)
    meshes = [e for e, c in rrd.items() if any("Mesh3D:vertex_positions" in x for x in c)]
    assert len(meshes) == 25 and all(e.startswith("/library/robot/") for e in meshes)
    g = visible_mesh_geoms(model)[0]   # the pelvis mesh
    entity = next(e for e in meshes if e.endswith("/" + model.mesh(model.geom_dataid[g]).name))
    times, poses = timed(rrd[entity], "InstancePoses3D:translations")
    assert all(len(p) == 2 for p in poses)
    frame = len(times) // 2
    for robot, traj in enumerate(entries):
        data = kinematics(model, expected_qpos(traj, times[frame]))
        assert np.allclose(poses[frame][robot], data.geom_xpos[g], atol=1e-5)


def test_rollout_recording_draws_the_robot_beside_its_reference(tmp_path, model, scene):
    traj = spin_hop()
    ref = LoopedReference(traj)
    t = np.linspace(0.0, 0.5, 21)
    sampled = ref.at(t)
    qpos = np.tile(model.qpos0, (len(t), 1))
    qpos[:, 0:3] += sampled["p"] - sampled["p"][0]
    roll = RobotRollout(t=t, qpos=qpos, com=sampled["p"], foot_pos=sampled["foot_pos"],
                        foot_force=sampled["foot_force"], reference=reference_over(ref, t[-1]),
                        series={"reward": {"total": np.linspace(0, 1, len(t))}}, summary="{}")
    path = record_rollout(tmp_path / "roll.rrd", scene, roll, entity="eval", side_offset=1.0)
    rerun_verify(path)
    rrd = read_rrd(path)
    times, translations = timed(rrd["/eval/robot/world/robot/cassie-pelvis"],
                                "Transform3D:translation")
    assert np.allclose(times, t)
    pelvis = model.body("cassie-pelvis").id
    assert np.allclose(translations[7][0], kinematics(model, qpos[7]).xpos[pelvis], atol=1e-5)
    offset = next(c for c in rrd["/eval/reference"] if "Transform3D:translation" in c)
    assert offset["static"] and np.allclose(offset["Transform3D:translation"][0], [[0, 1, 0]])
    assert "/eval/reference/world/srbm/body" in rrd and "/eval/plots/reward/total" in rrd
    with pytest.raises(ValueError, match="qpos"):
        RobotRollout(t=t, qpos=qpos[:-1])
