"""The robot in MuJoCo for the environment: the model, its name-based index map and the PD servos.

Everything is addressed by the names of the robot description (:class:`srbm.robot_model.RobotModel`:
base body, motors, passive joints, feet), so a base on a free joint (MuJoCo Menagerie's models)
and one on 3 slide joints + a ball joint (the Cassie simulator's ``cassie.xml``) both work. A
model without a floor gets one (a plane named ``floor``) when it is loaded from a file.

The joint PD loop runs inside MuJoCo at the simulation rate: each motor's actuator is turned
into a position servo on its joint (``gain = kp / gear^2``, ``bias = [0, -kp / gear^2,
-kd / gear^2]``, ``ctrl = gear * q_target``), so that the joint torque is
``kp (q_target - q) - kd qdot``, clipped by the actuator's force range to the motor's torque
limit ``gear * ctrlrange``.
"""

from __future__ import annotations

import functools
import json
import os
from dataclasses import dataclass

import mujoco
import numpy as np

from srbm.errors import ConfigError
from srbm.robot_model import RobotModel, joint_actuators, load_model, load_spec, resolve_mjcf, standing_qpos

FLOOR_GEOM = "floor"


def _id(model, kind, name: str, robot: RobotModel) -> int:
    index = mujoco.mj_name2id(model, kind, name)
    if index < 0:
        raise KeyError(f"the {robot.name} model has no {kind.name[5:].lower()} named {name!r} "
                       f"(robot.model names it)")
    return index


def _has_floor(model) -> bool:
    for g in range(model.ngeom):
        if model.geom_bodyid[g] == 0 and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
            return True
    return False


def build_model(mjcf: str | os.PathLike | None = None, robot: RobotModel | None = None):
    """The compiled robot model (see :func:`srbm.robot_model.load_model`) with a floor."""
    robot = RobotModel.from_plain(robot)
    model = load_model(mjcf, robot)
    if _has_floor(model):
        return model
    path = resolve_mjcf(mjcf, robot)
    if path is None:
        raise RuntimeError(f"the {robot.name} model has no floor and no file to add one to")
    return add_floor(load_spec(path, robot))


def add_floor(spec) -> "mujoco.MjModel":
    spec.worldbody.add_geom(name=FLOOR_GEOM, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.125],
                            conaffinity=15, condim=3)
    return spec.compile()


@dataclass
class RobotLayout:
    """Where each named quantity of the robot description lives in qpos, qvel, the actuators and
    the bodies (motors in the description's order)."""

    pelvis_body: int
    pelvis_qpos_pos: np.ndarray      # (3,) qpos addresses of the pelvis x, y, z
    pelvis_qpos_quat: np.ndarray     # (4,) qpos addresses of the pelvis quaternion (w, x, y, z)
    pelvis_dof_lin: np.ndarray       # (3,) dofs of the pelvis linear velocity (world frame)
    pelvis_dof_ang: np.ndarray       # (3,) dofs of the pelvis angular velocity (body frame)
    motor_qpos: np.ndarray           # (motors,) in robot.motors order
    motor_dof: np.ndarray            # (motors,)
    motor_actuator: np.ndarray       # (motors,) actuator ids
    gear: np.ndarray                 # (motors,)
    torque_limit: np.ndarray         # (motors,) joint torque limit = gear * ctrlrange
    held_qpos: np.ndarray            # (held,) robot.held_joints: actuated, held at the standing pose
    held_actuator: np.ndarray        # (held,)
    held_gear: np.ndarray            # (held,)
    held_limit: np.ndarray           # (held,) joint torque limit = gear * ctrlrange
    passive_qpos: np.ndarray         # (passive,) in robot.passive_joints order
    passive_dof: np.ndarray          # (passive,)
    foot_body: np.ndarray            # (2,) left, right
    foot_geoms: tuple[np.ndarray, np.ndarray]   # colliding geoms of each foot
    floor_geom: int
    robot_dofs: np.ndarray           # every dof but the floating base's
    robot_bodies: np.ndarray         # every body but the world
    joint_qpos: dict[str, int]       # hinge/slide joint name -> qpos address
    joint_dof: dict[str, int]        # joint name -> first dof
    robot: RobotModel                # the description the names came from

    @classmethod
    def from_model(cls, model, robot: RobotModel | None = None) -> "RobotLayout":
        """The layout of ``model`` under ``robot``'s names (None: the default robot's)."""
        robot = RobotModel.from_plain(robot)
        J = mujoco.mjtObj.mjOBJ_JOINT
        pelvis = _id(model, mujoco.mjtObj.mjOBJ_BODY, robot.base_body, robot)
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
                raise ValueError(f"the base body {robot.base_body!r} must have a free joint, or 3 slide joints "
                                 "and a ball joint")
            order = [int(np.argmax(np.abs(model.jnt_axis[j]))) for j in slides]
            if sorted(order) != [0, 1, 2] or model.body_parentid[pelvis] != 0:
                raise ValueError(f"the slide joints of {robot.base_body!r} must be along the world x, y and z axes")
            by_axis = [slides[order.index(k)] for k in range(3)]
            pos = np.array([model.jnt_qposadr[j] for j in by_axis])
            lin = np.array([model.jnt_dofadr[j] for j in by_axis])
            quat = np.arange(model.jnt_qposadr[balls[0]], model.jnt_qposadr[balls[0]] + 4)
            ang = np.arange(model.jnt_dofadr[balls[0]], model.jnt_dofadr[balls[0]] + 3)
        base_dofs = set(lin.tolist()) | set(ang.tolist())

        motor_jnt = [_id(model, J, n, robot) for n in robot.motors]
        actuators = joint_actuators(model, motor_jnt, robot.motors)
        gear = model.actuator_gear[actuators, 0].copy()
        held_jnt = [_id(model, J, n, robot) for n in robot.held_joints]
        held = joint_actuators(model, held_jnt, robot.held_joints)
        held_gear = model.actuator_gear[held, 0].copy()
        passive_jnt = [_id(model, J, n, robot) for n in robot.passive_joints]
        feet = np.array([_id(model, mujoco.mjtObj.mjOBJ_BODY, n, robot) for n in robot.foot_bodies])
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
            held_qpos=np.array([model.jnt_qposadr[j] for j in held_jnt], dtype=int), held_actuator=held,
            held_gear=held_gear,
            held_limit=held_gear * np.abs(model.actuator_ctrlrange[held]).max(axis=1) if held.size else np.zeros(0),
            passive_qpos=np.array([model.jnt_qposadr[j] for j in passive_jnt], dtype=int),
            passive_dof=np.array([model.jnt_dofadr[j] for j in passive_jnt], dtype=int),
            foot_body=feet, foot_geoms=foot_geoms, floor_geom=int(floor),
            robot_dofs=np.array([d for d in range(model.nv) if d not in base_dofs]),
            robot_bodies=np.arange(1, model.nbody),
            joint_qpos=joint_qpos, joint_dof=joint_dof, robot=robot,
        )

    def dofs_of(self, joints: list[str] | None) -> np.ndarray:
        if joints is None:
            return self.robot_dofs
        missing = [j for j in joints if j not in self.joint_dof]
        if missing:
            raise KeyError(f"unknown joints {missing}; known: {sorted(self.joint_dof)}")
        return np.array([self.joint_dof[j] for j in joints])


def configure_pd(model, layout: RobotLayout, kp: np.ndarray, kd: np.ndarray) -> None:
    """Turn the motors into joint-space PD servos with the motors' torque limits, and the held
    joints' actuators into servos of the description's gains (in place)."""
    kp = np.asarray(kp, float)
    kd = np.asarray(kd, float)
    n = len(layout.motor_actuator)
    if kp.shape != (n,) or kd.shape != (n,):
        raise ValueError(f"kp and kd need one value per motor ({n})")
    for k, a in enumerate(layout.motor_actuator):
        _servo(model, a, layout.gear[k], layout.torque_limit[k], kp[k], kd[k])
    robot = layout.robot
    for k, a in enumerate(layout.held_actuator):
        _servo(model, a, layout.held_gear[k], layout.held_limit[k], robot.held_kp, robot.held_kd)


def _servo(model, a: int, g: float, torque_limit: float, kp: float, kd: float) -> None:
    """Actuator ``a`` as a position servo on its joint: torque kp (ctrl / g - q) - kd qdot, clipped."""
    limit = torque_limit / g
    model.actuator_gaintype[a] = mujoco.mjtGain.mjGAIN_FIXED
    model.actuator_biastype[a] = mujoco.mjtBias.mjBIAS_AFFINE
    model.actuator_gainprm[a, :] = 0.0
    model.actuator_gainprm[a, 0] = kp / g**2
    model.actuator_biasprm[a, :] = 0.0
    model.actuator_biasprm[a, 1] = -kp / g**2
    model.actuator_biasprm[a, 2] = -kd / g**2
    model.actuator_ctrllimited[a] = 0
    model.actuator_forcelimited[a] = 1
    model.actuator_forcerange[a] = [-limit, limit]


def nominal_qpos(model, robot: RobotModel | None = None) -> np.ndarray:
    return standing_qpos(model, robot)


def foot_site_point(model, layout: RobotLayout) -> np.ndarray:
    """The robot's point foot in its foot body's frame (3,): the offset of its foot sites
    (``robot.foot_sites``), which must sit on the foot bodies at the same offset in both feet."""
    robot = layout.robot            # two foot sites: RobotModel.check
    points = []
    for site, body in zip(robot.foot_sites, layout.foot_body):
        s = _id(model, mujoco.mjtObj.mjOBJ_SITE, site, robot)
        if model.site_bodyid[s] != body:
            raise ConfigError(f"the {robot.name}'s foot site {site} is not on its foot body "
                              f"{mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(body))}: "
                              "the env's foot point is an offset in the foot body's frame; set env.observation.foot_point")
        points.append(model.site_pos[s].copy())
    if not np.allclose(points[0], points[1], atol=1e-9):
        raise ConfigError(f"the {robot.name}'s foot sites {robot.foot_sites} sit at different offsets in their "
                          f"feet ({points[0].tolist()}, {points[1].tolist()}): set env.observation.foot_point")
    return points[0]


@functools.lru_cache(maxsize=8)
def _described_foot_point(robot_json: str) -> tuple[float, ...]:
    robot = RobotModel.from_plain(json.loads(robot_json))
    model = build_model(None, robot)
    return tuple(float(x) for x in foot_site_point(model, RobotLayout.from_model(model, robot)))


def described_foot_point(robot: RobotModel) -> list[float]:
    """:func:`foot_site_point` of ``robot``'s own model (loaded once per description)."""
    return list(_described_foot_point(json.dumps(robot.to_plain(), sort_keys=True, default=str)))


def foot_rest_offset(model, layout: RobotLayout, foot_point: np.ndarray) -> np.ndarray:
    """Height (2,) of each foot point above the lowest point of that foot's collision geoms,
    in the nominal standing pose: the foot point's height when the foot stands flat."""
    data = mujoco.MjData(model)
    data.qpos[:] = nominal_qpos(model, layout.robot)
    mujoco.mj_forward(model, data)
    out = np.zeros(2)
    for f, b in enumerate(layout.foot_body):
        point = data.xpos[b] + data.xmat[b].reshape(3, 3) @ foot_point
        out[f] = point[2] - lowest_point(model, data, layout.foot_geoms[f])
    return out


def lowest_point(model, data, geoms) -> float:
    """Lowest world z over the given geoms (capsules, spheres and meshes exactly, others by their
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
        elif model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and model.geom_dataid[g] >= 0:
            mesh = model.geom_dataid[g]
            start = model.mesh_vertadr[mesh]
            verts = model.mesh_vert[start:start + model.mesh_vertnum[mesh]]
            z = center[2] + float(np.min(verts @ data.geom_xmat[g].reshape(3, 3)[2]))
        else:
            z = center[2] - model.geom_rbound[g]
        low = min(low, z)
    return float(low)

