"""What the retargeting needs to know about the robot's model, looked up by name once (the names:
the robot description, :class:`srbm.robot_model.RobotModel`).

:class:`Kinematics` holds a private copy of the model (contacts disabled: the IK and the
measurements only need kinematics and the closed-chain rows) and the addresses of the pelvis,
the foot points, the limited joints, the springs and the motors. :meth:`Kinematics.measure`
evaluates, in plain MuJoCo, what the retargeting is judged by: whole-body CoM, foot points,
pelvis orientation, closed-chain residual and joint margins of one configuration.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np

from srbm.robot_model import RobotModel, joint_actuators

EQUALITY = int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)   # an int: comparing an array to the enum is ~10x slower


def _id(model, kind, name: str, robot: RobotModel) -> int:
    index = mujoco.mj_name2id(model, kind, name)
    if index < 0:
        raise KeyError(f"the {robot.name} model has no {kind.name[5:].lower()} named {name!r} (robot.model names it)")
    return index


def quaternion_qpos_starts(model) -> np.ndarray:
    """qpos addresses where a 4-number quaternion block starts (ball joints, free joints + 3)."""
    starts = []
    for j in range(model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL:
            starts.append(model.jnt_qposadr[j])
        elif model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            starts.append(model.jnt_qposadr[j] + 3)
    return np.array(starts, dtype=int)


@dataclass
class Measurement:
    com: np.ndarray          # (3,) whole-body CoM (subtree CoM of the pelvis)
    feet: np.ndarray         # (2, 3) foot points
    pelvis_quat: np.ndarray  # (4,) w, x, y, z
    loop_error: float        # largest norm of a connect constraint's 3-vector residual, m
    joint_margin: float      # min over limited joints of the distance to the range, rad


class Kinematics:
    def __init__(self, model, robot: RobotModel | None = None) -> None:
        self.robot = robot = RobotModel.from_plain(robot)   # None: the default robot's description
        self.model = copy.deepcopy(model)
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        m = self.model
        self.data = mujoco.MjData(m)
        self.pelvis = _id(m, mujoco.mjtObj.mjOBJ_BODY, robot.base_body, robot)
        if m.body_parentid[self.pelvis] != 0:
            raise ValueError(f"{robot.base_body!r} must be a child of the world body")
        self.foot_sites = np.array([_id(m, mujoco.mjtObj.mjOBJ_SITE, s, robot) for s in robot.foot_sites])
        self.foot_bodies = np.array([_id(m, mujoco.mjtObj.mjOBJ_BODY, b, robot) for b in robot.foot_bodies])
        self._check_root()
        self.quat_starts = quaternion_qpos_starts(m)
        limited = (m.jnt_limited.astype(bool) & (m.jnt_type == mujoco.mjtJoint.mjJNT_HINGE)) | \
                  (m.jnt_limited.astype(bool) & (m.jnt_type == mujoco.mjtJoint.mjJNT_SLIDE))
        self.limited_joints = np.flatnonzero(limited)
        self.limited_qpos = m.jnt_qposadr[self.limited_joints]
        self.limited_range = m.jnt_range[self.limited_joints]
        self.spring_dofs = np.array([m.jnt_dofadr[_id(m, mujoco.mjtObj.mjOBJ_JOINT, j, robot)]
                                     for j in robot.spring_joints], dtype=int)
        # the actuated joints the policy does not command (the H1's torso and arms), held at the
        # standing pose: the retargeting freezes them
        self.held_dofs = np.array([m.jnt_dofadr[_id(m, mujoco.mjtObj.mjOBJ_JOINT, j, robot)]
                                   for j in robot.held_joints], dtype=int)
        # motors: the joint each drives, its gear and its joint-torque limit gear * ctrlrange
        # (the description's, in its order: a model's other actuators, e.g. arms, are not motors here)
        act = joint_actuators(m, [_id(m, mujoco.mjtObj.mjOBJ_JOINT, n, robot) for n in robot.motors], robot.motors)
        self.motor_names = list(robot.motors)
        self.motor_dofs = np.array([m.jnt_dofadr[m.actuator_trnid[a, 0]] for a in act], dtype=int)
        gear = np.array([m.actuator_gear[a, 0] for a in act])
        ctrl = np.array([np.max(np.abs(m.actuator_ctrlrange[a])) for a in act])
        self.torque_limit = np.abs(gear) * ctrl
        self.root_dofs = np.arange(6)
        self.leg_dofs = np.arange(6, m.nv)
        self.mass = float(m.body_subtreemass[self.pelvis])

    def _check_root(self) -> None:
        """qpos[0:3] must be the pelvis position and qpos[3:7] its quaternion (both layouts)."""
        m = self.model
        types = list(m.jnt_type[:4])
        free = types[:1] == [mujoco.mjtJoint.mjJNT_FREE]
        slides = types == [mujoco.mjtJoint.mjJNT_SLIDE] * 3 + [mujoco.mjtJoint.mjJNT_BALL] and \
            np.allclose(m.jnt_axis[:3], np.eye(3))
        if not (free or slides) or m.jnt_bodyid[0] != self.pelvis:
            raise ValueError(f"the base body {self.robot.base_body!r} must be on a free joint or on x/y/z slides + "
                             "a ball joint")
        if slides and not np.allclose(m.qpos0[:3], m.body_pos[self.pelvis]):
            raise ValueError(f"the slides of {self.robot.base_body!r} must have ref equal to the body position")

    # ------------------------------------------------------------------ evaluation
    def forward(self, qpos: np.ndarray) -> mujoco.MjData:
        """Positions, CoM and constraint rows (efc_pos, efc_J) of ``qpos`` in ``self.data``."""
        d = self.data
        d.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)
        mujoco.mj_makeConstraint(self.model, d)
        return d

    def equality_rows(self, d=None) -> tuple[np.ndarray, np.ndarray]:
        """The closed-chain residual (n,) and Jacobian (n, nv) of the current ``self.data``."""
        d = self.data if d is None else d
        rows = np.flatnonzero(d.efc_type == EQUALITY)
        jac = d.efc_J.reshape(d.nefc, self.model.nv)[rows] if not mujoco.mj_isSparse(self.model) \
            else _dense_efc_j(self.model, d)[rows]
        return d.efc_pos[rows].copy(), jac.copy()

    def measure(self, qpos: np.ndarray) -> Measurement:
        d = self.forward(qpos)
        pos, _ = self.equality_rows(d)
        return Measurement(com=d.subtree_com[self.pelvis].copy(), feet=d.site_xpos[self.foot_sites].copy(),
                           pelvis_quat=d.xquat[self.pelvis].copy(),
                           loop_error=float(np.max(np.linalg.norm(pos.reshape(-1, 3), axis=1))) if pos.size else 0.0,
                           joint_margin=self.joint_margin(qpos))

    def joint_margin(self, qpos: np.ndarray) -> float:
        q = np.asarray(qpos)[self.limited_qpos]
        lo, hi = self.limited_range.T
        return float(np.min(np.minimum(q - lo, hi - q))) if q.size else np.inf

    def site_jacobian(self, site: int) -> np.ndarray:
        jac = np.zeros((3, self.model.nv))
        mujoco.mj_jacSite(self.model, self.data, jac, None, int(site))
        return jac

    def com_jacobian(self) -> np.ndarray:
        jac = np.zeros((3, self.model.nv))
        mujoco.mj_jacSubtreeCom(self.model, self.data, jac, self.pelvis)
        return jac


def _dense_efc_j(model, d) -> np.ndarray:
    dense = np.zeros((d.nefc, model.nv))
    mujoco.mju_sparse2dense(dense, d.efc_J, d.efc_J_rownnz, d.efc_J_rowadr, d.efc_J_colind)
    return dense
