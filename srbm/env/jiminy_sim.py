"""The environment on a second simulator: Jiminy (``env.backend=jiminy``, chosen by ``env/sim=jiminy``).

The policy's interface stays ours: the same observation (:class:`~srbm.env.sim.StepState` in our
MuJoCo joint order and conventions), the same actions (PD set-points of ``env.pd``'s gains at
``env.rates.policy_hz``), the same rewards and terminations. Only the simulated robot changes:
gym_jiminy_zoo's Cassie (a URDF of its own on Pinocchio, the achilles rods as distance
constraints, 4 contact points per foot), stepped by Jiminy with the joint PD in its controller at
``env.sim.timestep`` (its explicit-Euler step too). The jiminy extra provides it
(``pip install -e '.[jiminy]'``); srbm imports Jiminy only when this backend is built.

:class:`JiminyRobot` offers what :class:`~srbm.env.locomotion_env.LocomotionEnv` uses of
:class:`~srbm.env.sim.BatchedRobot`. The map between the models is data, ``env.jiminy``
(conf/env/sim/jiminy.yaml; schema srbm/env/schema.py, JiminyConfig): our joint -> the Jiminy
joint, a sign and an offset (ours = sign * Jiminy's + offset), our base and feet -> Jiminy
frames. The base: MuJoCo's quaternion (w, x, y, z) is Pinocchio's (x, y, z, w); its linear
velocity is in the world frame in MuJoCo, in the pelvis frame in Jiminy (``R^T v``); the angular
velocity is in the pelvis frame in both.

Read from Jiminy, each step: the base pose and velocities, the mapped joints, the whole-robot CoM,
its velocity and the angular momentum about it (of Jiminy's masses), the foot points
(``env.observation.foot_point`` in the foot frames) and their velocities, and the contact forces
of the floor on each foot (the sum over that foot's contact points). Our joints that the Jiminy
model lacks read zero velocity; the heel spring its standing value (rigid, as in Jiminy), the
achilles-rod ball, foot crank and plantar rod the angles that close cassie.xml's loops in the
mapped state (:class:`MirrorLoops`). A *mirror* MuJoCo model (``models[i]``, ``datas[i]``) is posed in the
mapped state after every step: it serves the drawings (``datas[i].xpos``) and
``floor_contact`` of the bodies other than the feet (Jiminy's only colliding bodies are the
feet, so a fallen pelvis goes through its floor; the mirror's geoms say when ours would touch).
Its ``xfrc_applied`` on the base body is the push the events ask for, applied in Jiminy at the
base's centre of mass.

Randomization (``JIMINY_EVENT_TERMS``): ``policy_rate``, ``push``, ``random_pushes``,
``speed_step``, ``speed_changes`` and the turn commands (``turn``, ``random_turns``,
``command_mix``, :mod:`srbm.env.turns`) act as on MuJoCo; ``ground_friction`` sets Jiminy's contact
friction; ``body_mass`` scales the mass (and inertia) of the Jiminy link of each of our bodies
that has one (bodies Jiminy lacks draw their factor and leave it unused, so the draws match
MuJoCo's); ``joint_damping`` scales Jiminy's damping of each mapped joint (motors 1 N m s/rad,
springs theirs, the tarsus none); ``joint_stiffness`` scales the Jiminy springs' stiffness (the
heel spring, which Jiminy lacks, draws and leaves its factor). Every other event edits a MuJoCo model (``terrain``):
:class:`JiminyLocomotionEnv` refuses it, and ``env.terrain``, by name.

Differences between the models that this map does not close (values read off both models):
the URDF's inertias (larger, 1.4-1.9x the largest principal moment), 1.43 kg less mass (no
achilles rod, heel spring, foot crank, plantar rod bodies), no heel spring (the rod ends rigidly on
the tarsus), the reflected rotor inertias (0.2 vs 0.038-0.093 kg m^2), the motors' torque-speed
derating (``env.jiminy.motor_velocity_limit``), no passive joint damping but the knee spring's,
the contact model (hard constraints, 4 points per foot, friction 0.5 unless set).
``env.jiminy.match`` closes some of them one at a time, taking the MuJoCo model's values
(``MUJOCO_MATCHES``: ``rotor_inertia``, ``masses``, ``joint_damping``);
``env.jiminy.motor_velocity_limit=false`` drops the derating and ``env.jiminy.contacts`` sets the
contact model (conf/robustness/sim_gap.yaml runs each, docs/jiminy.md reports them).
"""

from __future__ import annotations

import math
import os
from typing import Callable

import mujoco
import numpy as np

from srbm import rotations as quat
from srbm.env.events import EVENT_TERMS
from srbm.env.locomotion_env import LocomotionEnv, as_config
from srbm.env.robot import RobotLayout
from srbm.env.schema import EnvConfig, JiminyConfig
from srbm.env.randomization import _uniform, event_bodies
from srbm.env.sim import StepState
from srbm.errors import ConfigError
from srbm.registry import Registry

JIMINY_EVENT_TERMS: Registry[Callable[..., None]] = Registry("randomization term (jiminy backend)")
# events that touch no MuJoCo model (the step length, the mirror's xfrc_applied, the commands)
SHARED_EVENTS = ("policy_rate", "push", "random_pushes", "speed_step", "speed_changes",
                 "turn", "random_turns", "command_mix")        # the env's own: nothing edits a model


def jiminy_modules():
    """``(jiminy_py.core, pinocchio, jiminy_py)``; a ConfigError when the extra is missing."""
    try:
        import jiminy_py
        import jiminy_py.core as jiminy
        import pinocchio as pin    # bundled with jiminy_py, on the path once it is imported
    except ImportError:
        raise ConfigError("env.backend=jiminy needs the jiminy extra: pip install -e '.[jiminy]' "
                          "(jiminy_py, gym_jiminy_zoo)") from None
    return jiminy, pin, jiminy_py


# ---------------------------------------------------------------------- the Jiminy robot
def build_simulator(cfg: JiminyConfig):
    """A Jiminy ``Simulator`` of the robot ``cfg`` describes, built as gym_jiminy builds its
    robots: the URDF with a free-flyer, ``cfg.locked`` joints removed (locked at 0), the hardware
    file (motors, sensors, contact points on the colliding bodies' mesh bounding boxes, of
    which ``contact_corners`` are kept), the options file, ``cfg.rods`` as distance constraints."""
    jiminy, pin, _ = jiminy_modules()
    from importlib.resources import files

    from jiminy_py.robot import load_hardware_description_file
    from jiminy_py.simulator import Simulator

    missing = [k for k in ("package", "urdf", "base_frame") if not getattr(cfg, k)]
    if missing:
        raise ConfigError(f"env.jiminy.{missing[0]} is not set (env/sim=jiminy sets it)")
    try:
        root = files(str(cfg.package))
    except ModuleNotFoundError:
        raise ConfigError(f"env.jiminy.package: no Python package {cfg.package!r}; "
                          "pip install -e '.[jiminy]'") from None
    paths = {k: str(root / getattr(cfg, k)) for k in ("urdf", "hardware", "options") if getattr(cfg, k)}
    for key, path in paths.items():
        if not os.path.isfile(path):
            raise ConfigError(f"env.jiminy.{key}: no file {path}")
    urdf = paths["urdf"]
    pm, cm, vm = jiminy.build_models_from_urdf(urdf, has_freeflyer=True, build_visual_model=True,
                                               mesh_package_dirs=[os.path.dirname(urdf)])
    both = sorted(set(cfg.locked) & set(cfg.springs))
    if both:
        raise ConfigError(f"env.jiminy: {both[0]} is both locked and a spring")
    unknown = [n for n in (*cfg.locked, *cfg.springs) if not pm.existJointName(n)]
    if unknown:
        raise ConfigError(f"env.jiminy: the URDF has no joint {unknown[0]!r}")
    if cfg.locked:
        pm, (cm, vm) = pin.buildReducedModel(pm, [cm, vm], [pm.getJointId(n) for n in cfg.locked],
                                             pin.neutral(pm))
    robot = jiminy.Robot()
    robot.initialize(pm, cm, vm)
    if "hardware" in paths:
        load_hardware_description_file(robot, paths["hardware"], avoid_instable_collisions=True, verbose=False)
    sim = Simulator(robot)
    if "options" in paths:
        sim.import_options(paths["options"])
    robot = sim.robot
    for name, rod in cfg.rods.items():
        for end, frame, point in (("a", rod.frame_a, rod.point_a), ("b", rod.frame_b, rod.point_b)):
            if not robot.pinocchio_model.existFrame(str(frame)):
                raise ConfigError(f"env.jiminy.rods.{name}.frame_{end}: the URDF has no frame {frame!r}")
            robot.add_frame(f"srbm_rod_{name}_{end}", str(frame), pin.SE3(np.eye(3), np.asarray(point, float)))
        constraint = jiminy.DistanceConstraint(f"srbm_rod_{name}_a", f"srbm_rod_{name}_b")
        constraint.baumgarte_freq = float(rod.baumgarte_freq)
        robot.add_constraint(f"srbm_rod_{name}", constraint)
    if cfg.contact_corners is not None:     # Jiminy names them <body>_<k>_BoundingBox_<corner>
        keep = {int(c) for c in cfg.contact_corners}
        robot.remove_contact_points([n for n in robot.contact_frame_names if int(n.split("_")[-1]) not in keep])
    return sim


def _configure(sim, cfg: JiminyConfig, timestep: float) -> None:
    """The engine's rates, its friction, no telemetry; the motors' velocity limit, and their
    friction off (their damping is the internal dynamics', so that events can scale it)."""
    opts = sim.engine.get_options()
    opts["stepper"]["controllerUpdatePeriod"] = float(timestep)
    opts["stepper"]["sensorsUpdatePeriod"] = float(timestep)
    for key in list(opts["telemetry"]):
        if key.startswith("enable"):
            opts["telemetry"][key] = False
    if cfg.friction is not None:
        opts["contacts"]["friction"] = float(cfg.friction)
    contacts = dict(cfg.contacts or {})
    unknown = sorted(set(contacts) - set(opts["contacts"]))
    if unknown:
        raise ConfigError(f"env.jiminy.contacts: Jiminy has no contact option {unknown[0]!r} "
                          f"(it has {', '.join(sorted(opts['contacts']))})")
    for key, value in contacts.items():
        opts["contacts"][key] = type(opts["contacts"][key])(value)
    sim.engine.set_options(opts)
    for motor in sim.robot.motors:
        mo = motor.get_options()
        mo["enableVelocityLimit"] = bool(cfg.motor_velocity_limit)
        mo["enableFriction"] = False
        motor.set_options(mo)


# ---------------------------------------------------------------------- the map
class JointMap:
    """``env.jiminy.joints`` resolved on both models: for each mapped joint of ours its qpos and
    dof, and its Jiminy joint's q index, width (1, or 2 for a (cos, sin) joint), v index (-1 where
    the Jiminy model locked the joint: it reads ``offset`` and velocity 0), sign and offset."""

    def __init__(self, cfg: JiminyConfig, layout: RobotLayout, pm) -> None:
        robot = layout.robot
        need = [j for j in (*robot.motors, *robot.passive_joints) if j not in cfg.joints]
        if need:
            raise ConfigError(f"env.jiminy.joints maps no Jiminy joint to {', '.join(need)} "
                              "(every motor and observed passive joint needs one)")
        unknown = [j for j in cfg.joints if j not in layout.joint_qpos]
        if unknown:
            raise ConfigError(f"env.jiminy.joints: the {robot.name} model has no joint {unknown[0]!r}")
        self.names = list(cfg.joints)
        self.mj_qpos = np.array([layout.joint_qpos[n] for n in self.names], dtype=int)
        self.mj_dof = np.array([layout.joint_dof[n] for n in self.names], dtype=int)
        self.sign = np.array([float(cfg.joints[n].sign) for n in self.names])
        self.offset = np.array([float(cfg.joints[n].offset) for n in self.names])
        if not np.all(np.abs(self.sign) == 1.0):
            raise ConfigError("env.jiminy.joints: every sign must be +1 or -1")
        self.jiminy = [str(cfg.joints[n].joint) for n in self.names]
        self.jq = np.full(len(self.names), -1)
        self.jnq = np.zeros(len(self.names), dtype=int)
        self.jv = np.full(len(self.names), -1)
        self.jid = np.zeros(len(self.names), dtype=int)
        for k, name in enumerate(self.jiminy):
            if not pm.existJointName(name):
                continue           # locked (a reduced model), or a typo: checked by the caller
            jid = pm.getJointId(name)
            joint = pm.joints[jid]
            if joint.nv != 1 or joint.nq not in (1, 2):
                raise ConfigError(f"env.jiminy.joints: {name} is not a 1-dof joint")
            self.jid[k], self.jq[k], self.jnq[k], self.jv[k] = jid, joint.idx_q, joint.nq, joint.idx_v
        self.live = self.jv >= 0
        self.index = {n: k for k, n in enumerate(self.names)}
        root = pm.joints[1]
        if pm.names[1] != "root_joint" or root.nq != 7 or root.idx_q != 0:
            raise ConfigError("the Jiminy model must have its free-flyer first (root_joint, q[0:7], v[0:6])")
        self.pos, self.quat = layout.pelvis_qpos_pos, layout.pelvis_qpos_quat
        self.lin, self.ang = layout.pelvis_dof_lin, layout.pelvis_dof_ang

    def angles(self, q: np.ndarray) -> np.ndarray:
        """The mapped Jiminy joints' angles (locked ones 0)."""
        out = np.zeros(len(self.names))
        for k in np.flatnonzero(self.live):
            a = self.jq[k]
            out[k] = math.atan2(q[a + 1], q[a]) if self.jnq[k] == 2 else q[a]
        return out

    def to_jiminy(self, qpos: np.ndarray, qvel: np.ndarray, q: np.ndarray, v: np.ndarray) -> None:
        """Our (qpos, qvel) into Jiminy's (q, v), in place (q's other entries kept)."""
        unit = qpos[self.quat] / np.linalg.norm(qpos[self.quat])
        w, x, y, z = unit
        q[0:3] = qpos[self.pos]
        q[3:7] = (x, y, z, w)
        rot = quat.to_matrix(unit)
        v[0:3] = rot.T @ qvel[self.lin]
        v[3:6] = qvel[self.ang]
        theta = (qpos[self.mj_qpos] - self.offset) * self.sign
        for k in np.flatnonzero(self.live):
            a = self.jq[k]
            if self.jnq[k] == 2:
                q[a], q[a + 1] = math.cos(theta[k]), math.sin(theta[k])
            else:
                q[a] = theta[k]
            v[self.jv[k]] = qvel[self.mj_dof[k]] * self.sign[k]

    def from_jiminy(self, q: np.ndarray, v: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Jiminy's (q, v) into our (qpos, qvel), in place (their unmapped entries kept); returns
        the base's rotation matrix."""
        qpos[self.pos] = q[0:3]
        qpos[self.quat] = quat.canonical(np.array([q[6], q[3], q[4], q[5]]))
        rot = quat.to_matrix(qpos[self.quat])
        qvel[self.lin] = rot @ v[0:3]
        qvel[self.ang] = v[3:6]
        qpos[self.mj_qpos] = self.sign * self.angles(q) + self.offset
        jv = np.where(self.live, self.jv, 0)
        qvel[self.mj_dof] = np.where(self.live, self.sign * v[jv], 0.0)
        return rot


class MirrorLoops:
    """The mirror's joints that the Jiminy model lacks and that close a loop of the MuJoCo model
    (Cassie's achilles-rod ball joint, foot crank and plantar rod), solved so that the model's
    connect constraints hold in the mapped state: damped Gauss-Newton on the anchors' distance,
    from the previous solution (one or two iterations a step). Without it they would read their
    standing values and the drawing would show the rods off the legs. Sprung joints among them
    (the heel spring, rigid in Jiminy) keep their standing value; nothing else changes."""

    def __init__(self, model: mujoco.MjModel, mapped: list[str], base_body: int, nominal_qpos: np.ndarray,
                 num: int, tol: float = 1e-5, iterations: int = 6) -> None:
        self.model = model
        self.eqs = [e for e in range(model.neq)
                    if model.eq_type[e] == mujoco.mjtEq.mjEQ_CONNECT and model.eq_active0[e]]
        width = {int(mujoco.mjtJoint.mjJNT_BALL): (4, 3), int(mujoco.mjtJoint.mjJNT_HINGE): (1, 1),
                 int(mujoco.mjtJoint.mjJNT_SLIDE): (1, 1)}        # (qpos, dofs)
        joints = [j for j in range(model.njnt)          # the base's own joints (cassie.xml: 3 slides, a ball) are mapped
                  if int(model.jnt_type[j]) in width and model.jnt_stiffness[j] == 0
                  and int(model.jnt_bodyid[j]) != int(base_body)
                  and mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) not in set(mapped)]
        qpos = [np.arange(model.jnt_qposadr[j], model.jnt_qposadr[j] + width[int(model.jnt_type[j])][0]) for j in joints]
        dofs = [np.arange(model.jnt_dofadr[j], model.jnt_dofadr[j] + width[int(model.jnt_type[j])][1]) for j in joints]
        self.qpos = np.concatenate(qpos).astype(int) if joints else np.zeros(0, int)
        self.dofs = np.concatenate(dofs).astype(int) if joints else np.zeros(0, int)
        self.active = bool(self.eqs) and len(self.dofs) > 0
        self.values = np.tile(nominal_qpos[self.qpos], (num, 1))
        self.tol, self.iterations = float(tol), int(iterations)
        self._jac = np.zeros((3, model.nv))
        self._step = np.zeros(model.nv)

    def residual(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """The connect anchors' offsets (3 per constraint) and their Jacobian in the loop dofs
        (``data`` after mj_kinematics and mj_comPos)."""
        m, jac = self.model, self._jac
        r, J = [], []
        for e in self.eqs:
            ends = []
            for body, anchor in ((m.eq_obj1id[e], m.eq_data[e, 0:3]), (m.eq_obj2id[e], m.eq_data[e, 3:6])):
                point = data.xpos[body] + data.xmat[body].reshape(3, 3) @ anchor
                mujoco.mj_jac(m, data, jac, None, point, body)
                ends.append((point, jac[:, self.dofs].copy()))
            r.append(ends[0][0] - ends[1][0])
            J.append(ends[0][1] - ends[1][1])
        return np.concatenate(r), np.vstack(J)

    def close(self, i: int, data: mujoco.MjData) -> float:
        """Robot ``i``'s loop joints solved in ``data`` (its mapped joints set); the largest
        anchor offset left (m)."""
        if not self.active:
            return 0.0
        m = self.model
        data.qpos[self.qpos] = self.values[i]
        worst = math.inf
        for _ in range(self.iterations):
            mujoco.mj_kinematics(m, data)
            mujoco.mj_comPos(m, data)
            r, J = self.residual(data)
            worst = float(np.abs(r).max())
            if worst < self.tol:
                break
            step = -J.T @ np.linalg.solve(J @ J.T + 1e-9 * np.eye(len(r)), r)
            self._step[:] = 0.0
            self._step[self.dofs] = step * min(1.0, 0.5 / max(float(np.abs(step).max()), 1e-12))
            mujoco.mj_integratePos(m, data.qpos, self._step, 1.0)
        self.values[i] = data.qpos[self.qpos]
        return worst


# ---------------------------------------------------------------------- the robots
class JiminyRobot:
    """``num`` Jiminy simulations of the robot, one ``Simulator`` each, behind the interface of
    :class:`~srbm.env.sim.BatchedRobot` (see the module docstring)."""

    def __init__(self, model, layout: RobotLayout, num: int, *, kp, kd, substeps: int, foot_point,
                 cfg: JiminyConfig, max_joint_velocity: float = 1e3) -> None:
        jiminy, pin, _ = jiminy_modules()
        self._pin = pin
        self.base = model                 # MuJoCo: the layout's, the mirror's, the step length's (opt.timestep)
        self.layout = layout
        self.num = int(num)
        self.cfg = cfg
        self.dt = float(model.opt.timestep)
        self.models = [model] * self.num              # the mirror: unchanged by randomization
        self.datas = [mujoco.MjData(model) for _ in range(self.num)]
        self.base_substeps = int(substeps)
        self.substeps = np.full(self.num, self.base_substeps, dtype=int)
        self.latency_substeps = 0
        self.foot_point = np.asarray(foot_point, float)
        self.max_joint_velocity = float(max_joint_velocity)
        robot = layout.robot
        from srbm.env.robot import nominal_qpos

        self.nominal_qpos = nominal_qpos(model, robot)
        self.nominal_motor = self.nominal_qpos[layout.motor_qpos].copy()
        self.body_id = {model.body(b).name: b for b in range(model.nbody)}
        self.loops = MirrorLoops(model, list(cfg.joints), layout.pelvis_body, self.nominal_qpos, self.num)
        self._body_of_geom = model.geom_bodyid.tolist()
        self._foot_bodies = set(int(b) for b in layout.foot_body)

        self.sims = []
        for _ in range(self.num):
            sim = build_simulator(cfg)
            _configure(sim, cfg, self.dt)
            self.sims.append(sim)
        jr = self.sims[0].robot
        pm = jr.pinocchio_model
        self.map = JointMap(cfg, layout, pm)
        missing = [self.map.jiminy[k] for k in np.flatnonzero(~self.map.live)
                   if self.map.names[k] in robot.motors or self.map.jiminy[k] not in cfg.locked]
        if missing:
            raise ConfigError(f"env.jiminy.joints: the Jiminy robot has no joint {missing[0]!r}")
        for name in (cfg.base_frame, *cfg.foot_frames):
            if not pm.existFrame(name):
                raise ConfigError(f"env.jiminy: the Jiminy robot has no frame {name!r}")
        if len(cfg.foot_frames) != len(layout.foot_body):
            raise ConfigError(f"env.jiminy.foot_frames needs one frame per foot ({len(layout.foot_body)})")

        # motors: in our order, their Jiminy command slot, gear, q and v index, map sign / offset
        rows = [self.map.index[m] for m in robot.motors]
        self._m_sign, self._m_offset = self.map.sign[rows], self.map.offset[rows]
        self._mq, self._mv = self.map.jq[rows], self.map.jv[rows]
        slot = {int(mo.joint_index): k for k, mo in enumerate(jr.motors)}
        try:
            self._slot = np.array([slot[int(self.map.jid[r])] for r in rows])
        except KeyError:
            raise ConfigError("env.jiminy.joints: a motor of ours maps to a Jiminy joint without a motor") from None
        self._gear = np.array([jr.motors[s].get_options()["mechanicalReduction"] for s in self._slot])
        self.kp, self.kd = np.asarray(kp, float), np.asarray(kd, float)
        self.torque_limit = np.asarray(layout.torque_limit, float)
        self._targets = np.zeros((self.num, len(rows)))         # Jiminy's joint angles
        # the internal dynamics: damping of every damped dof, springs
        nv = pm.nv
        damping = np.zeros(nv)
        for s, mo in zip(self._slot, self._mv):
            damping[mo] = abs(float(jr.motors[s].get_options()["frictionViscousPositive"]))
        springs = [(pm.joints[pm.getJointId(n)], c) for n, c in cfg.springs.items()]
        for joint, c in springs:
            damping[joint.idx_v] = float(c.damping)
        self.base_damping = damping
        self._damping = np.tile(damping, (self.num, 1))
        self._spring_q = np.array([j.idx_q for j, _ in springs], dtype=int)
        self._spring_nq = np.array([j.nq for j, _ in springs], dtype=int)
        self._spring_v = np.array([j.idx_v for j, _ in springs], dtype=int)
        self._spring_k = np.array([float(c.stiffness) for _, c in springs])
        self._spring_k_now = np.tile(self._spring_k, (self.num, 1))   # per robot (joint_stiffness)
        ours = {str(c.joint): n for n, c in cfg.joints.items()}
        self.spring_of_joint = {ours[name]: n for n, name in enumerate(cfg.springs) if name in ours}
        self._spring_rest = np.array([float(c.rest) for _, c in springs])
        self._damped = np.flatnonzero(damping > 0)
        # masses: each link's theoretical inertia, scaled per robot at its reset
        self.base_inertias = [pin.Inertia(jr.pinocchio_model_th.inertias[j]) for j in range(pm.njoints)]
        self._mass_factor = np.ones((self.num, pm.njoints))
        self._inertia_factor = np.ones((self.num, pm.njoints))
        self.link_of_body = self._links(model, pm)
        self.base_friction = float(self.sims[0].engine.get_options()["contacts"]["friction"])
        self._friction = np.full(self.num, self.base_friction)
        for name in cfg.match:            # differences closed: the MuJoCo model's values instead
            MUJOCO_MATCHES.get(str(name))(self, model)
        # pushes: the mirror's xfrc_applied on our base body, at Jiminy's base CoM
        self._wrench = np.zeros((self.num, 6))
        base_inertia = self.base_inertias[1]
        for i, sim in enumerate(self.sims):
            sim.robot.add_frame("srbm_base_com", cfg.base_frame, pin.SE3(np.eye(3), np.array(base_inertia.lever)))
            sim.robot.controller = jiminy.FunctionalController(self._pd(i), self._internal(i))
            # continuous (evaluated at every Euler step, i.e. every timestep): a period equal to the
            # controller's makes jiminy_py 1.8.13's next step hang after engine.set_options (friction)
            sim.register_profile_force("srbm_base_com", self._push(i), 0.0)

        pm = self.sims[0].robot.pinocchio_model
        self._base_fid = pm.getFrameId(cfg.base_frame)
        self._foot_fid = [pm.getFrameId(n) for n in cfg.foot_frames]
        foot_joint = [pm.frames[f].parent for f in self._foot_fid]
        self._contact = [(int(idx), foot_joint.index(pm.frames[idx].parent))
                         for idx in self.sims[0].robot.contact_frame_indices
                         if pm.frames[idx].parent in foot_joint]
        self._pdata = [pin.Data(s.robot.pinocchio_model) for s in self.sims]
        self._q = [pin.neutral(pm) for _ in range(self.num)]
        self._v = [np.zeros(pm.nv) for _ in range(self.num)]
        # the foot orientations standing with the base level, heading +x; each foot point's height
        # above its lowest contact point there
        _, _, data = self.standing_pose()
        self.foot_quat_nominal = np.array([self._quat(data.oMf[f].rotation) for f in self._foot_fid])
        self.rest_offset = np.array([data.oMf[f].act(self.foot_point)[2]
                                     - min(data.oMf[c].translation[2] for c, g in self._contact if g == k)
                                     for k, f in enumerate(self._foot_fid)])
        self._diverged_since = np.zeros(self.num, dtype=bool)

    def standing_pose(self):
        """Both models standing, base level, heading +x: MuJoCo's data (after mj_kinematics), and
        the first Jiminy robot's Pinocchio model and data (frames placed)."""
        pin = self._pin
        data = mujoco.MjData(self.base)
        data.qpos[:] = self.nominal_qpos
        data.qpos[self.layout.pelvis_qpos_quat] = [1, 0, 0, 0]
        mujoco.mj_kinematics(self.base, data)
        pm = self.sims[0].robot.pinocchio_model
        q, v = pin.neutral(pm), np.zeros(pm.nv)
        self.map.to_jiminy(data.qpos, np.zeros(self.base.nv), q, v)
        pdata = pin.Data(pm)
        pin.framesForwardKinematics(pm, pdata, q)
        return data, pm, pdata

    def _links(self, model, pm) -> dict[int, int]:
        """Our body id -> the Jiminy joint whose link it is: the base's free-flyer, and each mapped
        joint's body (bodies Jiminy lacks or merged by a lock have none)."""
        links = {int(self.layout.pelvis_body): 1}
        for k, name in enumerate(self.map.names):
            if self.map.live[k]:
                links[int(model.jnt_bodyid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)])] = int(self.map.jid[k])
        return links

    @staticmethod
    def _quat(rot: np.ndarray) -> np.ndarray:
        return quat.from_matrix(rot)

    # ------------------------------------------------------------------ the controller
    def _pd(self, i: int):
        targets, kp, kd, limit = self._targets[i], self.kp, self.kd, self.torque_limit
        mq, mv, slot, gear = self._mq, self._mv, self._slot, self._gear

        def compute_command(t, q, v, sensors, command):
            """Every ``timestep`` (held in between): the joint PD torque, clipped to our motor
            limits, as the motor-side command Jiminy takes (it multiplies by the gear)."""
            tau = kp * (targets - q[mq]) - kd * v[mv]
            np.clip(tau, -limit, limit, out=tau)
            command[slot] = tau / gear
        return compute_command

    def _internal(self, i: int):
        damping, damped = self._damping[i], self._damped
        sq, snq, sv, k, rest = self._spring_q, self._spring_nq, self._spring_v, self._spring_k_now[i], self._spring_rest

        def internal_dynamics(t, q, v, sensors, u):
            """Every integration step: joint damping and the springs, as generalised forces."""
            u[damped] = -damping[damped] * v[damped]
            for n in range(len(sq)):
                a = sq[n]
                theta = math.atan2(q[a + 1], q[a]) if snq[n] == 2 else q[a]
                u[sv[n]] -= k[n] * (theta - rest[n])
        return internal_dynamics

    def _push(self, i: int):
        wrench = self._wrench[i]

        def force(t, q, v, f):
            f[:] = wrench
        return force

    def ctrl_for(self, targets: np.ndarray) -> np.ndarray:
        """Our joint set-points (N, motors) as the Jiminy joints' angles."""
        return (np.asarray(targets, float) - self._m_offset) * self._m_sign

    # ------------------------------------------------------------------ stepping
    def step(self, targets: np.ndarray) -> np.ndarray:
        """Advance every robot by one policy step towards ``targets`` (N, motors); (N,) True where
        the simulation diverged."""
        new = self.ctrl_for(targets)
        diverged = np.zeros(self.num, dtype=bool)
        pelvis = self.layout.pelvis_body
        for i, sim in enumerate(self.sims):
            self._wrench[i] = self.datas[i].xfrc_applied[pelvis]
            try:
                nstep = int(self.substeps[i])
                late = min(self.latency_substeps, nstep - 1) if self.latency_substeps else 0
                if late:
                    sim.engine.step(late * self.dt)        # the previous step's set-points still hold
                self._targets[i] = new[i]
                sim.engine.step((nstep - late) * self.dt)
                state = sim.engine.robot_states[0]
                q, v = state.q, state.v
                bad = not (np.isfinite(q).all() and float(np.abs(v).max()) <= self.max_joint_velocity)
            except Exception:  # noqa: BLE001 - a broken simulation must never stop a collector
                bad = True
            if bad:
                diverged[i] = True
                self._park(i)
            else:
                self._q[i][:], self._v[i][:] = q, v
        return diverged

    def _start(self, i: int, qpos: np.ndarray, qvel: np.ndarray) -> None:
        sim = self.sims[i]
        if sim.is_simulation_running:
            sim.stop()
        self._apply_parameters(i)
        q, v = self._q[i], self._v[i]
        self.map.to_jiminy(qpos, qvel, q, v)
        sim.start(q, v)
        for name, rod in self.cfg.rods.items():       # start() took each length from q
            if rod.length is not None:
                sim.robot.constraints.user[f"srbm_rod_{name}"].reference_distance = float(rod.length)
        self._pdata[i] = self._pin.Data(sim.robot.pinocchio_model)
        state = sim.engine.robot_states[0]
        q[:], v[:] = state.q, state.v

    def _apply_parameters(self, i: int) -> None:
        """Robot ``i``'s randomized masses and friction, before its simulation starts."""
        pin = self._pin
        sim = self.sims[i]
        th = sim.robot.pinocchio_model_th
        for j in range(1, len(self.base_inertias)):
            Y = self.base_inertias[j]
            m, c = float(self._mass_factor[i, j]), float(self._inertia_factor[i, j])
            th.inertias[j] = pin.Inertia(Y.mass * m, Y.lever, Y.inertia * c)
        opts = sim.engine.get_options()
        if opts["contacts"]["friction"] != self._friction[i]:
            opts["contacts"]["friction"] = float(self._friction[i])
            sim.engine.set_options(opts)

    def _park(self, i: int) -> None:
        """A diverged robot back in the nominal pose (finite readings until its reset)."""
        self._targets[i] = self.ctrl_for(self.nominal_motor[None])[0]
        self._wrench[i] = 0.0
        try:
            self._start(i, self.nominal_qpos, np.zeros(self.base.nv))
        except Exception:  # noqa: BLE001
            self._q[i][:] = 0.0
            self._v[i][:] = 0.0

    # ------------------------------------------------------------------ reset
    def reset(self, i: int, qpos: np.ndarray, qvel: np.ndarray, targets: np.ndarray) -> None:
        self._targets[i] = self.ctrl_for(np.asarray(targets, float)[None])[0]
        data = self.datas[i]
        data.xfrc_applied[:] = 0.0
        self._wrench[i] = 0.0
        self._start(i, np.asarray(qpos, float), np.asarray(qvel, float))

    def place(self, i: int, qpos: np.ndarray, com_xy: np.ndarray, clearance: float) -> np.ndarray:
        """``qpos`` with the base moved so that Jiminy's CoM is above ``com_xy`` and its lowest
        foot contact point ``clearance`` above the floor."""
        pin = self._pin
        pm = self.sims[i].robot.pinocchio_model
        data = pin.Data(pm)
        q, v = pin.neutral(pm), np.zeros(pm.nv)
        qpos = np.array(qpos, float)
        self.map.to_jiminy(qpos, np.zeros(self.base.nv), q, v)
        com = pin.centerOfMass(pm, data, q)
        pin.updateFramePlacements(pm, data)
        low = min(data.oMf[c].translation[2] for c, _ in self._contact)
        pos = self.layout.pelvis_qpos_pos
        qpos[pos[0]] += com_xy[0] - com[0]
        qpos[pos[1]] += com_xy[1] - com[1]
        qpos[pos[2]] += clearance - low
        return qpos

    # ------------------------------------------------------------------ reading
    def read(self) -> StepState:
        pin = self._pin
        n, lay = self.num, self.layout
        nv = self.base.nv
        qpos = np.tile(self.nominal_qpos, (n, 1))
        qvel = np.zeros((n, nv))
        rot = np.zeros((n, 3, 3))
        com, com_vel, angmom = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
        foot_pos, foot_vel = np.zeros((n, 2, 3)), np.zeros((n, 2, 3))
        foot_quat, foot_grf = np.zeros((n, 2, 4)), np.zeros((n, 2, 3))
        floor_contact = np.zeros((n, self.base.nbody), dtype=bool)
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for i, sim in enumerate(self.sims):
            q, v = self._q[i], self._v[i]
            pm, data = sim.robot.pinocchio_model, self._pdata[i]
            rot[i] = self.map.from_jiminy(q, v, qpos[i], qvel[i])
            pin.forwardKinematics(pm, data, q, v)
            pin.updateFramePlacements(pm, data)
            com[i] = pin.centerOfMass(pm, data, q, v)
            com_vel[i] = data.vcom[0]
            angmom[i] = pin.computeCentroidalMomentum(pm, data, q, v).angular
            for k, fid in enumerate(self._foot_fid):
                M = data.oMf[fid]
                arm = M.rotation @ self.foot_point
                foot_pos[i, k] = M.translation + arm
                vel = pin.getFrameVelocity(pm, data, fid, lwa)
                foot_vel[i, k] = vel.linear + np.cross(vel.angular, arm)
                foot_quat[i, k] = self._quat(M.rotation)
            forces = sim.robot.contact_forces
            for c, (idx, k) in enumerate(self._contact):
                foot_grf[i, k] += data.oMf[idx].rotation @ forces[c].linear
            # the mirror: our model in this state, for drawing and for the non-foot floor contacts
            mirror = self.datas[i]
            mirror.qpos[:] = qpos[i]
            mirror.qvel[:] = qvel[i]
            self.loops.close(i, mirror)
            qpos[i, self.loops.qpos] = mirror.qpos[self.loops.qpos]
            mujoco.mj_kinematics(self.base, mirror)
            mujoco.mj_collision(self.base, mirror)
            floor = lay.floor_geom
            for g1, g2 in mirror.contact.geom[:mirror.ncon].tolist():
                other = g2 if g1 == floor else g1 if g2 == floor else -1
                if other >= 0 and self._body_of_geom[other] not in self._foot_bodies:
                    floor_contact[i, self._body_of_geom[other]] = True
        force = np.sqrt((foot_grf * foot_grf).sum(axis=-1))
        floor_contact[:, lay.foot_body] = force > 0
        quat_base = qpos[:, lay.pelvis_qpos_quat]
        return StepState(
            qpos=qpos, qvel=qvel, pelvis_pos=qpos[:, lay.pelvis_qpos_pos].copy(), pelvis_quat=quat_base.copy(),
            pelvis_rot=rot, pelvis_angvel=qvel[:, lay.pelvis_dof_ang].copy(),
            com=com, com_vel=com_vel, angmom=angmom,
            foot_pos=foot_pos, foot_vel=foot_vel, foot_quat=foot_quat, foot_force=force, foot_grf=foot_grf,
            foot_height=foot_pos[..., 2] - self.rest_offset, floor_contact=floor_contact,
            joint_dof=lay.joint_dof, foot_quat_nominal=self.foot_quat_nominal, body_id=self.body_id,
        )


# ---------------------------------------------------------------------- closing the differences
MUJOCO_MATCHES: Registry[Callable[..., None]] = Registry("env.jiminy.match entry")


@MUJOCO_MATCHES.register("rotor_inertia")
def match_rotor_inertia(robot: JiminyRobot, model: mujoco.MjModel) -> None:
    """Each motor's reflected rotor inertia (joint side, armature x gear^2 in Jiminy) set to the
    MuJoCo joint's ``dof_armature`` (cassie.xml: 0.038, 0.038, 0.093, 0.093, 0.012 kg m^2 against
    the hardware file's 0.2 each)."""
    for sim in robot.sims:
        motors = sim.robot.motors
        for slot, gear, dof in zip(robot._slot, robot._gear, robot.map.mj_dof[[robot.map.index[m] for m in robot.layout.robot.motors]]):
            opts = motors[slot].get_options()
            opts["armature"] = float(model.dof_armature[dof]) / float(gear) ** 2
            motors[slot].set_options(opts)


@MUJOCO_MATCHES.register("masses")
def match_masses(robot: JiminyRobot, model: mujoco.MjModel) -> None:
    """Each Jiminy link's mass, centre of mass and inertia set to the MuJoCo bodies it stands
    for, read in the standing pose: its own body and the bodies Jiminy lacks below it (the
    achilles rod on the hip pitch link, the heel spring, foot crank and plantar rod on the
    tarsus), lumped rigidly. The whole robot then weighs cassie.xml's 33.31 kg."""
    pin = robot._pin
    lay = robot.layout
    data, pm, pdata = robot.standing_pose()
    world = {}
    for b in lay.robot_bodies.tolist():
        owner = int(b)
        while owner not in robot.link_of_body and owner > 0:
            owner = int(model.body_parentid[owner])
        if owner <= 0:
            continue
        rot = data.ximat[b].reshape(3, 3)
        part = pin.Inertia(float(model.body_mass[b]), data.xipos[b].copy(),
                           rot @ np.diag(model.body_inertia[b]) @ rot.T)
        link = robot.link_of_body[owner]
        world[link] = world[link] + part if link in world else part
    for link, inertia in world.items():
        robot.base_inertias[link] = pdata.oMi[link].actInv(inertia)
    for i in range(robot.num):        # the models the placement reads before the first episode
        th = robot.sims[i].robot.pinocchio_model_th
        for link, inertia in world.items():
            th.inertias[link] = robot.base_inertias[link]


@MUJOCO_MATCHES.register("contact")
def match_contact(robot: JiminyRobot, model: mujoco.MjModel) -> None:
    """Each foot's contact points moved onto the MuJoCo foot's capsules: for every capsule of the
    foot body that can touch the floor, the two ends of its bottom line in the standing pose (its
    axis' ends, the radius below): cassie.xml's 0.16 m line contact, where the hardware file has
    the toe mesh's bounding-box corners, a 0.18 x 0.027 m rectangle. The contact model stays
    Jiminy's."""
    pin = robot._pin
    lay = robot.layout
    data, pm, pdata = robot.standing_pose()
    capsule = int(mujoco.mjtGeom.mjGEOM_CAPSULE)
    points: dict[str, list[np.ndarray]] = {}
    for body, frame in zip(lay.foot_body, robot.cfg.foot_frames):
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body and int(model.geom_type[g]) == capsule
                 and (model.geom_contype[g] or model.geom_conaffinity[g])]
        if not geoms:
            raise ConfigError(f"env.jiminy.match=[contact]: the MuJoCo foot body {model.body(int(body)).name!r} "
                              "has no colliding capsule")
        place = pdata.oMf[pm.getFrameId(frame)]
        for g in geoms:
            rot = data.geom_xmat[g].reshape(3, 3)
            radius, half = float(model.geom_size[g, 0]), float(model.geom_size[g, 1])
            axis = rot[:, 2]
            down = np.array([0.0, 0.0, -1.0]) - axis * (-axis[2])
            down /= np.linalg.norm(down)
            for end in (-half, half):
                world = data.geom_xpos[g] + end * axis + radius * down
                points.setdefault(frame, []).append(place.actInv(world))
    for sim in robot.sims:
        jr = sim.robot
        parents = {pm.frames[pm.getFrameId(f)].parent for f in points}
        jr.remove_contact_points([n for n, idx in zip(jr.contact_frame_names, jr.contact_frame_indices)
                                  if jr.pinocchio_model.frames[idx].parent in parents])
        names = []
        for frame, pts in points.items():
            for n, p in enumerate(pts):
                names.append(f"srbm_contact_{frame}_{n}")
                jr.add_frame(names[-1], frame, pin.SE3(np.eye(3), np.asarray(p, float)))
        jr.add_contact_points(names)


@MUJOCO_MATCHES.register("joint_damping")
def match_joint_damping(robot: JiminyRobot, model: mujoco.MjModel) -> None:
    """Each mapped joint's damping set to the MuJoCo joint's ``dof_damping`` (the tarsus' 0.1
    N m s/rad is the one that differs; the motors' 1 and the knee spring's 0.1 agree)."""
    jmap = robot.map
    for k in np.flatnonzero(jmap.live):
        robot.base_damping[jmap.jv[k]] = float(model.dof_damping[jmap.mj_dof[k]])
    robot._damping[:] = robot.base_damping
    robot._damped = np.flatnonzero(robot.base_damping > 0)


# ---------------------------------------------------------------------- randomization
for _name in SHARED_EVENTS:
    JIMINY_EVENT_TERMS.register(_name)(EVENT_TERMS.get(_name))


@JIMINY_EVENT_TERMS.register("ground_friction")
def ground_friction(sim: JiminyRobot, i: int, rng: np.random.Generator, range=(0.35, 1.1)) -> None:  # noqa: A002
    """Jiminy's contact friction coefficient ~ U(range) (MuJoCo's: the floor's and the feet's)."""
    sim._friction[i] = _uniform(rng, range)


@JIMINY_EVENT_TERMS.register("body_mass")
def body_mass(sim: JiminyRobot, i: int, rng: np.random.Generator, range=(0.5, 1.5), bodies=None,  # noqa: A002
              per_element: bool = True, scale_inertia: bool = True) -> None:
    """The mass (and with ``scale_inertia`` the inertia) of the Jiminy link of each of ``bodies``
    (ours; null: every robot body) times f ~ U(range), drawn as on MuJoCo; bodies without a link
    in Jiminy (the rods, springs, crank) leave their draw unused."""
    ids = event_bodies(sim, bodies)
    factor = np.broadcast_to(_uniform(rng, range, size=len(ids) if per_element else None), (len(ids),))
    for b, f in zip(ids.tolist(), factor.tolist()):
        link = sim.link_of_body.get(int(b))
        if link is not None:
            sim._mass_factor[i, link] = f
            sim._inertia_factor[i, link] = f if scale_inertia else 1.0


@JIMINY_EVENT_TERMS.register("joint_stiffness")
def joint_stiffness(sim: JiminyRobot, i: int, rng: np.random.Generator, range=(0.8, 1.2), joints=None,  # noqa: A002
                    per_element: bool = True) -> None:
    """The stiffness of each of our ``joints`` (null: every MuJoCo joint with a spring) that is a
    Jiminy spring (``env.jiminy.springs``) times f ~ U(range), drawn per joint as on MuJoCo;
    springs Jiminy lacks (the heel's) leave their draw unused."""
    from srbm.env.randomization import sprung_joints

    ids = sprung_joints(sim, joints)
    factor = np.broadcast_to(_uniform(rng, range, size=len(ids) if per_element else None), (len(ids),))
    names = [mujoco.mj_id2name(sim.base, mujoco.mjtObj.mjOBJ_JOINT, int(j)) for j in ids.tolist()]
    for name, f in zip(names, factor.tolist()):
        n = sim.spring_of_joint.get(name)
        if n is not None:
            sim._spring_k_now[i, n] = sim._spring_k[n] * f


@JIMINY_EVENT_TERMS.register("joint_damping")
def joint_damping(sim: JiminyRobot, i: int, rng: np.random.Generator, range=(0.5, 3.5), joints=None,  # noqa: A002
                  per_element: bool = True) -> None:
    """Jiminy's damping of each mapped joint among ``joints`` (null: every joint of ours) times
    f ~ U(range), drawn per dof of ours as on MuJoCo."""
    dofs = sim.layout.dofs_of(joints)
    factor = np.broadcast_to(_uniform(rng, range, size=len(dofs) if per_element else None), (len(dofs),))
    jmap = sim.map
    where = {int(d): k for k, d in enumerate(jmap.mj_dof) if jmap.live[k]}
    damping = sim._damping[i]
    for d, f in zip(dofs.tolist(), factor.tolist()):
        k = where.get(int(d))
        if k is not None:
            jv = jmap.jv[k]
            damping[jv] = sim.base_damping[jv] * f


def unsupported_events(randomization_cfg) -> list[str]:
    """The declared event terms (``name (func)``) the Jiminy backend cannot apply."""
    from srbm.env.manager import plain

    terms = (plain(randomization_cfg or {}) or {}).get("terms") or {}
    return [f"{name} ({spec.get('func')})" for name, spec in terms.items()
            if isinstance(spec, dict) and str(spec.get("func")) not in JIMINY_EVENT_TERMS]


# ---------------------------------------------------------------------- the environment
class JiminyLocomotionEnv(LocomotionEnv):
    """:class:`~srbm.env.locomotion_env.LocomotionEnv` on :class:`JiminyRobot`s."""

    event_terms = JIMINY_EVENT_TERMS

    def __init__(self, env_cfg, reward_cfg, randomization_cfg, provider, **kwargs) -> None:
        jiminy_modules()
        cfg = as_config(EnvConfig, env_cfg)
        refused = unsupported_events(randomization_cfg)
        if refused:
            raise ConfigError(f"env.backend=jiminy cannot apply the randomization terms {', '.join(refused)}: "
                              f"they edit a MuJoCo model (it applies {', '.join(sorted(JIMINY_EVENT_TERMS))})")
        if cfg.terrain.enabled:
            raise ConfigError("env.backend=jiminy has a flat floor only: env.terrain.enabled=false")
        if kwargs.get("model") is not None:
            raise ConfigError("env.backend=jiminy builds its robot from env.jiminy, not from a MuJoCo model")
        if not cfg.jiminy.joints:
            raise ConfigError("env.backend=jiminy needs env.jiminy's joint map: choose env/sim=jiminy")
        super().__init__(env_cfg, reward_cfg, randomization_cfg, provider, **kwargs)

    def _make_sim(self, model, *, kp: np.ndarray, kd: np.ndarray, substeps: int) -> JiminyRobot:
        return JiminyRobot(model, self.layout, self.num_envs, kp=kp, kd=kd, substeps=substeps,
                           foot_point=self.foot_point, cfg=self.cfg.jiminy,
                           max_joint_velocity=float(self.cfg.sim.max_joint_velocity))
