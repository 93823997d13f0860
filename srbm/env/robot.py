"""Cassie in MuJoCo for the environment: the model, its name-based index map and the PD servos.

Everything is addressed by name (joints, actuators, bodies), so both the simulator's
``cassie.xml`` (pelvis on 3 slide joints + a ball joint, with a floor) and MuJoCo Menagerie's
``agility_cassie`` (a free joint; its ``scene.xml`` adds the floor) work. A model without a
floor gets one (a plane named ``floor``) when it is loaded from a file.

The joint PD loop runs inside MuJoCo at the simulation rate: each motor's actuator is turned
into a position servo on its joint (``gain = kp / gear^2``, ``bias = [0, -kp / gear^2,
-kd / gear^2]``, ``ctrl = gear * q_target``), so that the joint torque is
``kp (q_target - q) - kd qdot``, clipped by the actuator's force range to the motor's torque
limit ``gear * ctrlrange``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import mujoco
import numpy as np

from srbm.cassie_model import load_cassie_model, resolve_mjcf, standing_qpos

PELVIS_BODY = "cassie-pelvis"
MOTOR_JOINTS = ("left-hip-roll", "left-hip-yaw", "left-hip-pitch", "left-knee", "left-foot",
                "right-hip-roll", "right-hip-yaw", "right-hip-pitch", "right-knee", "right-foot")
PASSIVE_JOINTS = ("left-shin", "left-tarsus", "right-shin", "right-tarsus")
FOOT_BODIES = ("left-foot", "right-foot")
FLOOR_GEOM = "floor"


def _id(model, kind, name: str) -> int:
    index = mujoco.mj_name2id(model, kind, name)
    if index < 0:
        raise KeyError(f"the Cassie model has no {kind.name[5:].lower()} named {name!r}")
    return index


def _has_floor(model) -> bool:
    for g in range(model.ngeom):
        if model.geom_bodyid[g] == 0 and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
            return True
    return False


def build_model(mjcf: str | os.PathLike | None = None):
    """The compiled Cassie model (see :func:`srbm.cassie_model.load_cassie_model`) with a floor."""
    model = load_cassie_model(mjcf)
    if _has_floor(model):
        return model
    path = resolve_mjcf(mjcf)
    if path is None:
        raise RuntimeError("the Cassie model has no floor and no file to add one to")
    return add_floor(mujoco.MjSpec.from_file(str(path)))


def add_floor(spec) -> "mujoco.MjModel":
    spec.worldbody.add_geom(name=FLOOR_GEOM, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.125],
                            conaffinity=15, condim=3)
    return spec.compile()


@dataclass
class CassieLayout:
    """Where each named quantity lives in qpos, qvel, the actuators and the bodies."""

    pelvis_body: int
    pelvis_qpos_pos: np.ndarray      # (3,) qpos addresses of the pelvis x, y, z
    pelvis_qpos_quat: np.ndarray     # (4,) qpos addresses of the pelvis quaternion (w, x, y, z)
    pelvis_dof_lin: np.ndarray       # (3,) dofs of the pelvis linear velocity (world frame)
    pelvis_dof_ang: np.ndarray       # (3,) dofs of the pelvis angular velocity (body frame)
    motor_qpos: np.ndarray           # (10,) in MOTOR_JOINTS order
    motor_dof: np.ndarray            # (10,)
    motor_actuator: np.ndarray       # (10,) actuator ids
    gear: np.ndarray                 # (10,)
    torque_limit: np.ndarray         # (10,) joint torque limit = gear * ctrlrange
    passive_qpos: np.ndarray         # (4,) in PASSIVE_JOINTS order
    passive_dof: np.ndarray          # (4,)
    foot_body: np.ndarray            # (2,) left, right
    foot_geoms: tuple[np.ndarray, np.ndarray]   # colliding geoms of each foot
    floor_geom: int
    robot_dofs: np.ndarray           # every dof but the floating base's
    robot_bodies: np.ndarray         # every body but the world
    joint_qpos: dict[str, int]       # hinge/slide joint name -> qpos address
    joint_dof: dict[str, int]        # joint name -> first dof

    @classmethod
    def from_model(cls, model) -> "CassieLayout":
        J = mujoco.mjtObj.mjOBJ_JOINT
        pelvis = _id(model, mujoco.mjtObj.mjOBJ_BODY, PELVIS_BODY)
        pelvis_joints = [j for j in range(model.njnt) if model.jnt_bodyid[j] == pelvis]
        types = [int(model.jnt_type[j]) for j in pelvis_joints]
        if types == [mujoco.mjtJoint.mjJNT_FREE]:
            a, v = model.jnt_qposadr[pelvis_joints[0]], model.jnt_dofadr[pelvis_joints[0]]
            pos, quat = np.arange(a, a + 3), np.arange(a + 3, a + 7)
            lin, ang = np.arange(v, v + 3), np.arange(v + 3, v + 6)
        else:
            slides = [j for j in pelvis_joints if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE]
            balls = [j for j in pelvis_joints if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL]
            if len(slides) != 3 or len(balls) != 1:
                raise ValueError("the pelvis must have a free joint, or 3 slide joints and a ball joint")
            order = [int(np.argmax(np.abs(model.jnt_axis[j]))) for j in slides]
            if sorted(order) != [0, 1, 2] or model.body_parentid[pelvis] != 0:
                raise ValueError("the pelvis slide joints must be along the world x, y and z axes")
            by_axis = [slides[order.index(k)] for k in range(3)]
            pos = np.array([model.jnt_qposadr[j] for j in by_axis])
            lin = np.array([model.jnt_dofadr[j] for j in by_axis])
            quat = np.arange(model.jnt_qposadr[balls[0]], model.jnt_qposadr[balls[0]] + 4)
            ang = np.arange(model.jnt_dofadr[balls[0]], model.jnt_dofadr[balls[0]] + 3)
        base_dofs = set(lin.tolist()) | set(ang.tolist())

        motor_jnt = [_id(model, J, n) for n in MOTOR_JOINTS]
        actuators = []
        for j, name in zip(motor_jnt, MOTOR_JOINTS):
            match = [a for a in range(model.nu) if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
                     and model.actuator_trnid[a, 0] == j]
            if len(match) != 1:
                raise ValueError(f"expected exactly one actuator on joint {name!r}, found {len(match)}")
            actuators.append(match[0])
        actuators = np.array(actuators)
        gear = model.actuator_gear[actuators, 0].copy()
        passive_jnt = [_id(model, J, n) for n in PASSIVE_JOINTS]
        feet = np.array([_id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in FOOT_BODIES])
        colliding = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
        foot_geoms = tuple(np.flatnonzero((model.geom_bodyid == b) & colliding) for b in feet)
        floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM)
        if floor < 0:
            planes = [g for g in range(model.ngeom) if model.geom_bodyid[g] == 0
                      and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE]
            if not planes:
                raise ValueError("the model has no floor")
            floor = planes[0]
        joint_qpos, joint_dof = {}, {}
        for j in range(model.njnt):
            name = model.joint(j).name
            if name:
                joint_qpos[name] = int(model.jnt_qposadr[j])
                joint_dof[name] = int(model.jnt_dofadr[j])
        return cls(
            pelvis_body=pelvis, pelvis_qpos_pos=pos, pelvis_qpos_quat=quat, pelvis_dof_lin=lin,
            pelvis_dof_ang=ang,
            motor_qpos=np.array([model.jnt_qposadr[j] for j in motor_jnt]),
            motor_dof=np.array([model.jnt_dofadr[j] for j in motor_jnt]),
            motor_actuator=actuators, gear=gear,
            torque_limit=gear * np.abs(model.actuator_ctrlrange[actuators]).max(axis=1),
            passive_qpos=np.array([model.jnt_qposadr[j] for j in passive_jnt]),
            passive_dof=np.array([model.jnt_dofadr[j] for j in passive_jnt]),
            foot_body=feet, foot_geoms=foot_geoms, floor_geom=int(floor),
            robot_dofs=np.array([d for d in range(model.nv) if d not in base_dofs]),
            robot_bodies=np.arange(1, model.nbody),
            joint_qpos=joint_qpos, joint_dof=joint_dof,
        )

    def dofs_of(self, joints: list[str] | None) -> np.ndarray:
        if joints is None:
            return self.robot_dofs
        missing = [j for j in joints if j not in self.joint_dof]
        if missing:
            raise KeyError(f"unknown joints {missing}; known: {sorted(self.joint_dof)}")
        return np.array([self.joint_dof[j] for j in joints])


def configure_pd(model, layout: CassieLayout, kp: np.ndarray, kd: np.ndarray) -> None:
    """Turn the 10 motors into joint-space PD servos with the motors' torque limits (in place)."""
    kp = np.asarray(kp, float)
    kd = np.asarray(kd, float)
    if kp.shape != (10,) or kd.shape != (10,):
        raise ValueError("kp and kd need one value per motor (10)")
    for k, a in enumerate(layout.motor_actuator):
        g = layout.gear[k]
        limit = layout.torque_limit[k] / g
        model.actuator_gaintype[a] = mujoco.mjtGain.mjGAIN_FIXED
        model.actuator_biastype[a] = mujoco.mjtBias.mjBIAS_AFFINE
        model.actuator_gainprm[a, :] = 0.0
        model.actuator_gainprm[a, 0] = kp[k] / g**2
        model.actuator_biasprm[a, :] = 0.0
        model.actuator_biasprm[a, 1] = -kp[k] / g**2
        model.actuator_biasprm[a, 2] = -kd[k] / g**2
        model.actuator_ctrllimited[a] = 0
        model.actuator_forcelimited[a] = 1
        model.actuator_forcerange[a] = [-limit, limit]


def nominal_qpos(model) -> np.ndarray:
    return standing_qpos(model)


def foot_rest_offset(model, layout: CassieLayout, foot_point: np.ndarray) -> np.ndarray:
    """Height (2,) of each foot point above the lowest point of that foot's collision geoms,
    in the nominal standing pose: the foot point's height when the foot stands flat."""
    data = mujoco.MjData(model)
    data.qpos[:] = nominal_qpos(model)
    mujoco.mj_forward(model, data)
    out = np.zeros(2)
    for f, b in enumerate(layout.foot_body):
        point = data.xpos[b] + data.xmat[b].reshape(3, 3) @ foot_point
        out[f] = point[2] - lowest_point(model, data, layout.foot_geoms[f])
    return out


def lowest_point(model, data, geoms) -> float:
    """Lowest world z over the given geoms (capsules and spheres exactly, others by their
    bounding sphere)."""
    low = np.inf
    for g in geoms:
        center = data.geom_xpos[g]
        size = model.geom_size[g]
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE:
            axis = data.geom_xmat[g].reshape(3, 3)[:, 2]
            z = center[2] - abs(axis[2]) * size[1] - size[0]
        elif model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
            z = center[2] - size[0]
        else:
            z = center[2] - model.geom_rbound[g]
        low = min(low, z)
    return float(low)

