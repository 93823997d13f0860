"""A batch of robot simulations (one ``MjModel`` copy and ``MjData`` per robot) in one process.

Each robot owns its model copy, so dynamics randomization can change its masses, damping and
friction without touching the others; :attr:`BatchedRobot.base` keeps the defaults. A policy
step sets the PD set-points and runs ``mj_step`` ``substeps[i]`` times in one call (the PD
servo runs inside MuJoCo at the simulation rate, see :mod:`srbm.env.robot`). After stepping,
positions, CoM quantities and body velocities are refreshed for the current state
(``mj_kinematics``, ``mj_comPos``, ``mj_comVel``, ``mj_subtreeVel``) and read into arrays over
the batch (:class:`StepState`), which the observation, the rewards and the terminations use.

A robot whose simulation diverges (an exception, a MuJoCo warning such as a bad ``qacc``, a
non-finite or huge ``qpos``/``qvel``) is flagged; its state is then reset to the nominal pose so
that reading it stays finite until the environment resets the episode.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import mujoco
import numpy as np

from srbm import rotations as quat
from srbm.env.robot import RobotLayout, configure_pd, foot_rest_offset, lowest_point, nominal_qpos


SOLVERS = {"PGS": mujoco.mjtSolver.mjSOL_PGS, "CG": mujoco.mjtSolver.mjSOL_CG,
           "Newton": mujoco.mjtSolver.mjSOL_NEWTON}


INTEGRATORS = {"Euler": mujoco.mjtIntegrator.mjINT_EULER, "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
               "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT, "RK4": mujoco.mjtIntegrator.mjINT_RK4}


def configure_sim(model, *, solver: str, iterations: int, ls_iterations: int, timestep: float,
                  tolerance: float = 1e-8, integrator: str = "Euler") -> None:
    """Set MuJoCo's constraint solver, its iterations and tolerance, the integrator and the
    timestep on ``model`` (in place)."""
    if solver not in SOLVERS:
        raise ValueError(f"env.sim.solver must be one of {', '.join(SOLVERS)}, not {solver!r}")
    if integrator not in INTEGRATORS:
        raise ValueError(f"env.sim.integrator must be one of {', '.join(INTEGRATORS)}, not {integrator!r}")
    model.opt.integrator = INTEGRATORS[integrator]
    model.opt.tolerance = float(tolerance)
    if not timestep > 0 or int(iterations) < 1:
        raise ValueError(f"env.sim needs timestep > 0 and iterations >= 1 (got {timestep}, {iterations})")
    model.opt.solver = SOLVERS[solver]
    model.opt.iterations = int(iterations)
    model.opt.ls_iterations = int(ls_iterations)
    model.opt.timestep = float(timestep)


@dataclass
class StepState:
    """What the observation, rewards and terminations see, batched over N robots (world frame
    unless named otherwise)."""

    qpos: np.ndarray            # (N, nq)
    qvel: np.ndarray            # (N, nv)
    pelvis_pos: np.ndarray      # (N, 3)
    pelvis_quat: np.ndarray     # (N, 4) w, x, y, z, body -> world
    pelvis_rot: np.ndarray      # (N, 3, 3)
    pelvis_angvel: np.ndarray   # (N, 3) body frame
    com: np.ndarray             # (N, 3) whole-robot CoM
    com_vel: np.ndarray         # (N, 3)
    angmom: np.ndarray          # (N, 3) angular momentum about the CoM, world frame
    foot_pos: np.ndarray        # (N, 2, 3) foot points, left / right
    foot_vel: np.ndarray        # (N, 2, 3) velocity of the foot points
    foot_quat: np.ndarray       # (N, 2, 4) foot body orientations
    foot_force: np.ndarray      # (N, 2) magnitude of foot_grf
    foot_grf: np.ndarray        # (N, 2, 3) net contact force of the floor on each foot
    foot_height: np.ndarray     # (N, 2) foot point height above its height when standing flat
    floor_contact: np.ndarray   # (N, nbody) body b has a geom touching the floor
    # filled in by the environment
    action: np.ndarray | None = None          # (N, 10) in [-1, 1]
    prev_action: np.ndarray | None = None     # (N, 10)
    speed: np.ndarray | None = None           # (N,) commanded speed
    time: np.ndarray | None = None            # (N,) seconds since the episode started
    ref: dict[str, np.ndarray] = field(default_factory=dict)   # reference at the current time
    joint_dof: dict[str, int] = field(default_factory=dict)
    foot_quat_nominal: np.ndarray | None = None   # (2, 4) foot orientations standing, heading +x
    body_id: dict[str, int] = field(default_factory=dict)   # body name -> index of floor_contact
    srbm_inertia: np.ndarray | None = None    # (N, 3, 3) each robot's SRBM inertia J (its reference's)
    diverged: np.ndarray | None = None        # (N,) the simulation blew up this step
    reward: np.ndarray | None = None          # (N,) this step's reward (set before the terminations)
    steps: np.ndarray | None = None           # (N,) policy steps taken in the episode
    path: np.ndarray | None = None            # (N, 3) each robot's reference path: x0, y0 (m), heading (rad)
                                              # (srbm.env.path); None: the world x axis
    heading: np.ndarray | None = None         # (N,) the reference's heading frame, yaw (rad; srbm.env.turns); None: 0
    target_heading: np.ndarray | None = None  # (N,) the commanded heading (rad): the path's after the last turn


class BatchedRobot:
    def __init__(self, model, layout: RobotLayout, num: int, *, kp, kd, substeps: int,
                 foot_point, max_joint_velocity: float = 1e3) -> None:
        model = copy.deepcopy(model)
        configure_pd(model, layout, kp, kd)
        self.base = model
        self.layout = layout
        self.num = int(num)
        self.models = [copy.deepcopy(model) for _ in range(self.num)]
        self.datas = [mujoco.MjData(m) for m in self.models]
        self.base_substeps = int(substeps)
        self.substeps = np.full(self.num, self.base_substeps, dtype=int)
        self.latency_substeps = 0          # physics steps of the old set-points before the new ones
        self.foot_point = np.asarray(foot_point, float)
        self.rest_offset = foot_rest_offset(model, layout, self.foot_point)
        self.max_joint_velocity = float(max_joint_velocity)
        self.nominal_qpos = nominal_qpos(model, layout.robot)
        self.nominal_motor = self.nominal_qpos[layout.motor_qpos].copy()
        # the held joints' servo inputs: their standing angles, set at every reset
        self._held_ctrl = self.nominal_qpos[layout.held_qpos] * layout.held_gear

        # geom -> foot (0 / 1) or -1; body names for the floor-contact terms
        self._foot_of_geom = np.full(model.ngeom, -1, dtype=int)
        for f, geoms in enumerate(layout.foot_geoms):
            self._foot_of_geom[geoms] = f
        self._foot_of_geom_list = self._foot_of_geom.tolist()
        self._body_of_geom_list = model.geom_bodyid.tolist()   # randomization changes no geom's body
        self.body_id = {model.body(b).name: b for b in range(model.nbody)}
        self._sel = np.concatenate([[layout.pelvis_body], layout.foot_body])
        self._act = layout.motor_actuator
        self._act_is_range = bool(np.array_equal(self._act, np.arange(model.nu)))
        self._warnings = np.zeros(self.num, dtype=np.int64)
        self._force = np.zeros(6)

        # foot orientations in the nominal standing pose with the pelvis level, heading +x
        data = mujoco.MjData(model)
        data.qpos[:] = self.nominal_qpos
        data.qpos[layout.pelvis_qpos_quat] = [1, 0, 0, 0]
        mujoco.mj_kinematics(model, data)
        self.foot_quat_nominal = data.xquat[layout.foot_body].copy()

        n, nq, nv = self.num, model.nq, model.nv
        self._qpos = np.zeros((n, nq))
        self._qvel = np.zeros((n, nv))
        nb = model.nbody
        self._xpos = np.zeros((n, nb, 3))
        self._xmat = np.zeros((n, nb, 9))
        self._xquat = np.zeros((n, nb, 4))
        self._cvel = np.zeros((n, nb, 6))
        self._com = np.zeros((n, 3))
        self._comvel = np.zeros((n, 3))
        self._angmom = np.zeros((n, 3))
        self._foot_grf = np.zeros((n, 2, 3))
        self._floor_contact = np.zeros((n, nb), dtype=bool)

    # ------------------------------------------------------------------ control
    def ctrl_for(self, targets: np.ndarray) -> np.ndarray:
        """Actuator controls (position-servo inputs) for joint set-points (N, motors)."""
        return targets * self.layout.gear

    def step(self, targets: np.ndarray) -> np.ndarray:
        """Advance every robot by one policy step towards the set-points ``targets`` (N, motors).

        Returns a (N,) bool array: True where the simulation diverged.
        """
        ctrl = self.ctrl_for(targets)
        diverged = np.zeros(self.num, dtype=bool)
        late = self.latency_substeps
        for i in range(self.num):
            m, d = self.models[i], self.datas[i]
            try:
                nstep = int(self.substeps[i])
                if late:
                    delay = min(late, nstep - 1)
                    mujoco.mj_step(m, d, nstep=delay)      # the previous step's set-points still hold
                    nstep -= delay
                if self._act_is_range:
                    d.ctrl[:] = ctrl[i]
                else:
                    d.ctrl[self._act] = ctrl[i]
                mujoco.mj_step(m, d, nstep=nstep)
                # MuJoCo warns (and resets the data) on NaN / huge qpos, qvel, qacc; the speed
                # check also catches a NaN (a comparison with NaN is false)
                bad = (int(d.warning.number.sum()) > self._warnings[i]
                       or not float(np.abs(d.qvel).max()) <= self.max_joint_velocity
                       or not np.isfinite(d.qpos).all())
            except Exception:  # noqa: BLE001 - a broken simulation must never stop a collector
                bad = True
            if bad:
                diverged[i] = True
                self._park(i)
            self._refresh(i)
        return diverged

    def _park(self, i: int) -> None:
        """Put a diverged robot back in the nominal pose (finite readings until its reset)."""
        m, d = self.models[i], self.datas[i]
        mujoco.mj_resetData(m, d)
        d.qpos[:] = self.nominal_qpos
        d.ctrl[self.layout.held_actuator] = self._held_ctrl
        mujoco.mj_forward(m, d)
        self._warnings[i] = int(d.warning.number.sum())

    def _refresh(self, i: int) -> None:
        m, d = self.models[i], self.datas[i]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        mujoco.mj_subtreeVel(m, d)

    # ------------------------------------------------------------------ reset
    def reset(self, i: int, qpos: np.ndarray, qvel: np.ndarray, targets: np.ndarray) -> None:
        m, d = self.models[i], self.datas[i]
        mujoco.mj_resetData(m, d)
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        ctrl = self.ctrl_for(targets)
        if self._act_is_range:
            d.ctrl[:] = ctrl
        else:
            d.ctrl[self._act] = ctrl
            d.ctrl[self.layout.held_actuator] = self._held_ctrl
        mujoco.mj_forward(m, d)
        mujoco.mj_subtreeVel(m, d)
        self._warnings[i] = int(d.warning.number.sum())

    def place(self, i: int, qpos: np.ndarray, com_xy: np.ndarray, clearance: float) -> np.ndarray:
        """``qpos`` with the pelvis moved so that the robot's CoM is above ``com_xy`` and the
        lowest foot point ``clearance`` above the floor."""
        m, d = self.models[i], self.datas[i]
        qpos = np.array(qpos, float)
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        com = d.subtree_com[self.layout.pelvis_body]
        low = min(lowest_point(m, d, g) for g in self.layout.foot_geoms)
        pos = self.layout.pelvis_qpos_pos
        qpos[pos[0]] += com_xy[0] - com[0]
        qpos[pos[1]] += com_xy[1] - com[1]
        qpos[pos[2]] += clearance - low
        return qpos

    # ------------------------------------------------------------------ reading
    def _read_contacts(self, i: int, m, d, ncon: int) -> None:
        """Robot ``i``'s floor contacts: which bodies touch the floor, and the net force of the
        floor on each foot (world frame). A robot has a few contacts, so this is scalar Python
        (numpy calls on arrays of 1-4 rows cost more than the work)."""
        floor = self.layout.floor_geom
        foot_of_geom = self._foot_of_geom_list
        body_of_geom = self._body_of_geom_list
        contact = d.contact
        touching = []
        for k, (g1, g2) in enumerate(contact.geom[:ncon].tolist()):
            if g1 == floor:
                other, sign = g2, 1.0
            elif g2 == floor:
                other, sign = g1, -1.0
            else:
                continue
            self._floor_contact[i, body_of_geom[other]] = True
            foot = foot_of_geom[other]
            if foot >= 0:
                touching.append((k, foot, sign))
        if touching:
            f = self._force
            frames = contact.frame[:ncon]
            for k, foot, sign in touching:
                mujoco.mj_contactForce(m, d, k, f)
                # contact frame rows: normal (geom1 -> geom2), tangents; f acts on geom2
                world = frames[k].reshape(3, 3).T @ f[:3]
                self._foot_grf[i, foot] += world if sign > 0 else -world

    def read(self) -> StepState:
        lay = self.layout
        sel = self._sel
        pelvis = lay.pelvis_body
        self._foot_grf[:] = 0.0
        self._floor_contact[:] = False
        for i in range(self.num):
            m, d = self.models[i], self.datas[i]
            self._qpos[i] = d.qpos
            self._qvel[i] = d.qvel
            self._xpos[i] = d.xpos          # whole-array copies are cheaper than gathers
            self._xmat[i] = d.xmat
            self._xquat[i] = d.xquat
            self._cvel[i] = d.cvel
            self._com[i] = d.subtree_com[pelvis]
            self._comvel[i] = d.subtree_linvel[pelvis]
            self._angmom[i] = d.subtree_angmom[pelvis]
            ncon = d.ncon
            if ncon:
                self._read_contacts(i, m, d, ncon)
        n = self.num
        xpos, xquat = self._xpos[:, sel], self._xquat[:, sel]
        rot = self._xmat[:, sel].reshape(n, 3, 3, 3)
        cvel = self._cvel[:, lay.foot_body]
        foot_rot = rot[:, 1:]
        foot_pos = xpos[:, 1:] + np.einsum("nfij,j->nfi", foot_rot, self.foot_point)
        rel = foot_pos - self._com[:, None, :]
        foot_vel = cvel[:, :, 3:] + _cross(cvel[:, :, :3], rel)
        return StepState(
            qpos=self._qpos.copy(), qvel=self._qvel.copy(),
            pelvis_pos=xpos[:, 0], pelvis_quat=quat.canonical(xquat[:, 0]),
            pelvis_rot=rot[:, 0], pelvis_angvel=self._qvel[:, lay.pelvis_dof_ang].copy(),
            com=self._com.copy(), com_vel=self._comvel.copy(), angmom=self._angmom.copy(),
            foot_pos=foot_pos, foot_vel=foot_vel, foot_quat=xquat[:, 1:],
            foot_force=np.sqrt((self._foot_grf * self._foot_grf).sum(axis=-1)), foot_grf=self._foot_grf.copy(),
            foot_height=foot_pos[..., 2] - self.rest_offset,
            floor_contact=self._floor_contact.copy(),
            joint_dof=lay.joint_dof, foot_quat_nominal=self.foot_quat_nominal, body_id=self.body_id,
        )


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross(a, b)`` over the last axis (3), the same products without its overhead on
    small arrays."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out
