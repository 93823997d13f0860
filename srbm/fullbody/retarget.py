"""Full-body Cassie along an SRBM trajectory: inverse kinematics with mink, knot by knot.

At every knot the IK (mink, QP solver ``daqp``) asks for

* the whole-body CoM (subtree CoM of the pelvis) at the SRBM CoM ``p`` (``ComTask``);
* the pelvis orientation equal to the SRBM orientation ``q`` -- the paper's mapping (§V: the
  SRBM orientation is matched to Cassie's pelvis) -- (``FrameTask`` on the pelvis body);
* the foot points (sites ``left-foot-pt``/``right-foot-pt``) on their targets
  (:func:`srbm.fullbody.swing.foot_targets`: stance feet on the stored positions, swing feet on a
  lift-off -> apex -> touch-down path), soles level and toes along the heading (a small cost);
* the four closed-chain rods (connect equalities, ``EqualityConstraintTask``);
* a small ``PostureTask`` toward the standing pose (legs only; the shin and heel springs
  held near rest), inside the joint ranges (``ConfigurationLimit``); the description's
  ``held_joints`` (the H1's torso and arms, which the policy does not command) frozen at their
  starting angles (``DofFreezingTask`` as an equality constraint: left free, the IK swung the
  H1's arms and torso to their limits to move the CoM and then stalled, 3-6 cm off).

Each knot iterates (step = the QP's velocity for dt = 1) until every hard residual is under
its tolerance or the step stalls; the first knot starts from the standing pose with its loops
solved, every other knot from the previous one (and a library entry may start from its
neighbour's first knot).

Velocities: qvel is the manifold finite difference of neighbouring knots' qpos
(``mj_differentiatePos``; central inside a mode, one-sided at a mode's ends), then projected
(least change) onto the velocities that keep the rods closed (``J_eq qvel = 0``), keep the
stance feet still and reproduce the SRBM's CoM velocity and body angular velocity exactly.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass, field

import mink
import mujoco
import numpy as np

from srbm.robot_model import standing_qpos
from srbm.fullbody.config import RetargetConfig
from srbm.fullbody.model import Kinematics
from srbm.fullbody.swing import foot_targets
from srbm.rotations import angle as _quat_angle, from_matrix as _quat_of, to_matrix as _rotmat, yaw_matrix as _yaw_matrix
from srbm.trajectory import Trajectory

logging.getLogger("mink").setLevel(logging.WARNING)

RESIDUALS = ("com_error_m", "foot_error_m", "swing_foot_error_m", "loop_error_m", "joint_margin_rad",
             "pelvis_orientation_error_rad", "ik_iterations")


@dataclass
class FullBodyMotion:
    """Cassie's configuration and velocity at every knot of a trajectory, with residuals."""

    qpos: np.ndarray                  # (K, nq)
    qvel: np.ndarray                  # (K, nv)
    qpos_quat: np.ndarray             # qpos addresses where a quaternion block starts
    residuals: dict[str, np.ndarray]  # per-knot arrays, names in RESIDUALS
    foot_targets: np.ndarray          # (K, 2, 3) the IK's foot targets (stance and swing)
    meta: dict = field(default_factory=dict)

    def attach(self, tr: Trajectory) -> Trajectory:
        """A copy of ``tr`` carrying this motion (``qpos``, ``qvel``, ``fullbody``)."""
        return dataclasses.replace(tr, qpos=self.qpos, qvel=self.qvel, qpos_quat=self.qpos_quat,
                                   fullbody={k: np.asarray(v) for k, v in self.residuals.items()})

    @classmethod
    def from_trajectory(cls, tr: Trajectory) -> "FullBodyMotion":
        if tr.qpos is None:
            raise ValueError("the trajectory has no full-body states (qpos)")
        return cls(qpos=tr.qpos, qvel=tr.qvel, qpos_quat=tr.qpos_quat, residuals=dict(tr.fullbody or {}),
                   foot_targets=np.asarray(tr.foot_pos))


def retarget(tr: Trajectory, model, cfg: RetargetConfig | None = None, *,
             initial_qpos: np.ndarray | None = None, robot=None) -> FullBodyMotion:
    """Retarget one trajectory (builds a :class:`Retargeter`; reuse one for many)."""
    return Retargeter(model, cfg or RetargetConfig(), robot=robot).run(tr, initial_qpos=initial_qpos)


class Retargeter:
    """The IK problem for one model, reusable across trajectories (library entries)."""

    def __init__(self, model, cfg: RetargetConfig | None = None, *, robot=None) -> None:
        """``robot``: the :class:`srbm.robot_model.RobotModel` naming the model's parts (None: the
        default robot's)."""
        self.cfg = cfg = cfg or RetargetConfig()
        self.kin = kin = Kinematics(model, robot)
        m = kin.model
        self.configuration = mink.Configuration(m)
        self.com_task = mink.ComTask(cost=cfg.com_cost)
        self.pelvis_task = mink.FrameTask(kin.robot.base_body, "body", position_cost=0.0,
                                          orientation_cost=cfg.pelvis_orientation_cost)
        self.foot_tasks = [mink.FrameTask(site, "site", position_cost=cfg.stance_foot_cost,
                                          orientation_cost=cfg.foot_orientation_cost) for site in kin.robot.foot_sites]
        # the closed chains' task, for a model with equality constraints (none: an open-chain robot)
        self.loop_task = _ClosedChainTask(m, cost=cfg.loop_cost) if m.neq else None
        posture_cost = np.full(m.nv, cfg.posture_cost)
        posture_cost[kin.root_dofs] = 0.0
        posture_cost[kin.spring_dofs] = cfg.spring_posture_cost
        self.posture_task = mink.PostureTask(m, cost=posture_cost)
        self.tasks = [self.com_task, self.pelvis_task, *self.foot_tasks,
                      *([self.loop_task] if self.loop_task is not None else []), self.posture_task]
        self.limits = [mink.ConfigurationLimit(m)]
        self.constraints = [mink.DofFreezingTask(m, dof_indices=[int(i) for i in kin.held_dofs])] \
            if kin.held_dofs.size else None
        self.standing = self._standing_pose()
        self.posture_task.set_target(self.standing)
        d = kin.forward(self.standing)
        r_pelvis = d.xmat[kin.pelvis].reshape(3, 3)
        # the standing CoM in the pelvis frame, and the foot frames relative to the pelvis yaw
        self.com_in_pelvis = r_pelvis.T @ (d.subtree_com[kin.pelvis] - d.xpos[kin.pelvis])
        yaw0 = _yaw_matrix(_yaw_of(r_pelvis))
        self.foot_rel = [yaw0.T @ d.site_xmat[s].reshape(3, 3) for s in kin.foot_sites]

    # ------------------------------------------------------------------ the standing pose
    def _standing_pose(self) -> np.ndarray:
        """The model's standing configuration with its closed chains solved (IK on the rods)."""
        q = standing_qpos(self.kin.model, self.kin.robot)
        conf = self.configuration
        conf.update(q)
        posture = mink.PostureTask(self.kin.model, cost=self.posture_task.cost.copy())
        posture.set_target(q)
        if self.loop_task is None:
            return conf.q
        for _ in range(self.cfg.first_knot_iterations):
            pos, _ = self.kin.equality_rows(conf.data)
            if np.max(np.abs(pos)) < self.cfg.loop_tol_m:
                break
            v = mink.solve_ik(conf, [self.loop_task, posture], 1.0, self.cfg.solver,
                              damping=self.cfg.damping, limits=self.limits)
            conf.integrate_inplace(v, 1.0)
        else:
            raise RuntimeError("the standing pose's closed chains did not close")
        return conf.q

    def initial_pose(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The standing pose with its pelvis placed so that CoM = p and orientation = q."""
        qpos = self.standing.copy()
        qpos[3:7] = q / np.linalg.norm(q)
        qpos[0:3] = p - _rotmat(q) @ self.com_in_pelvis
        return qpos

    # ------------------------------------------------------------------ one trajectory
    def run(self, tr: Trajectory, initial_qpos: np.ndarray | None = None) -> FullBodyMotion:
        cfg, kin = self.cfg, self.kin
        if not all(np.all(np.isfinite(a)) for a in (tr.t, tr.p, tr.q, tr.v, tr.w, tr.foot_pos)):
            raise ValueError("the trajectory holds NaN or inf values: nothing to retarget")
        if initial_qpos is not None and np.shape(initial_qpos) != (kin.model.nq,):
            raise ValueError(f"initial_qpos has shape {np.shape(initial_qpos)}, the model nq = {kin.model.nq}")
        start = time.perf_counter()
        targets = foot_targets(tr, cfg.swing_apex_m, cfg.swing_reach_m)
        orientations = self._foot_orientations(tr)
        k_n, nq = tr.num_knots, kin.model.nq
        qpos = np.zeros((k_n, nq))
        iterations = np.zeros(k_n, dtype=int)
        current = self.initial_pose(tr.p[0], tr.q[0]) if initial_qpos is None else np.array(initial_qpos, float)
        step = np.zeros(kin.model.nv)
        for k in range(k_n):
            limit = cfg.first_knot_iterations if k == 0 else cfg.max_iterations
            if k >= 2 and cfg.predict:
                # first-order predictor: continue the last knot-to-knot motion (on the manifold)
                h0, h1 = tr.t[k - 1] - tr.t[k - 2], tr.t[k] - tr.t[k - 1]
                if h0 > 0 and h1 > 0:
                    mujoco.mj_differentiatePos(kin.model, step, h0, qpos[k - 2], qpos[k - 1])
                    current = current.copy()
                    mujoco.mj_integratePos(kin.model, current, step, h1)
                    lo, hi = kin.limited_range.T
                    current[kin.limited_qpos] = np.clip(current[kin.limited_qpos], lo, hi)
            current, iterations[k] = self._solve_knot(current, tr.p[k], tr.q[k], targets[k], orientations[k],
                                                      tr.contact[k], limit)
            qpos[k] = current
        ik_time = time.perf_counter() - start
        qvel = self.velocities(tr, qpos)
        residuals = self.residuals(tr, qpos, targets)
        residuals["ik_iterations"] = iterations
        return FullBodyMotion(qpos=qpos, qvel=qvel, qpos_quat=kin.quat_starts.copy(), residuals=residuals,
                              foot_targets=targets,
                              meta={"ik_time_s": ik_time, "total_time_s": time.perf_counter() - start,
                                    "ik_iterations": int(iterations.sum()),
                                    "config": dataclasses.asdict(cfg)})

    def _foot_orientations(self, tr: Trajectory) -> np.ndarray:
        """(K, 2, 4) foot frame targets: level, toes along the pelvis heading (kept from touch-down
        for a stance foot, so a planted foot does not twist on the ground)."""
        yaw = tr.yaw()
        out = np.zeros((tr.num_knots, 2, 4))
        for foot in range(2):
            heading = yaw.copy()
            stance = tr.contact[:, foot]
            for k in range(1, tr.num_knots):
                if stance[k] and stance[k - 1]:
                    heading[k] = heading[k - 1]
            for k in range(tr.num_knots):
                out[k, foot] = _quat_of(_yaw_matrix(heading[k]) @ self.foot_rel[foot])
        return out

    def _solve_knot(self, qpos, p, q, targets, orientations, contact, limit) -> tuple[np.ndarray, int]:
        cfg, conf = self.cfg, self.configuration
        conf.update(qpos)
        self.com_task.set_target(p)
        self.pelvis_task.set_target(mink.SE3(wxyz_xyz=np.concatenate([q / np.linalg.norm(q), np.zeros(3)])))
        for f, task in enumerate(self.foot_tasks):
            task.set_target(mink.SE3(wxyz_xyz=np.concatenate([orientations[f], targets[f]])))
            task.set_position_cost(cfg.stance_foot_cost if contact[f] else cfg.swing_foot_cost)
        it = 0
        for it in range(limit + 1):
            if self._converged(p, targets, contact):
                break
            if it == limit:
                break
            try:
                v = mink.solve_ik(conf, self.tasks, 1.0, cfg.solver, damping=cfg.damping, limits=self.limits,
                                  constraints=self.constraints)
            except mink.NoSolutionFound:
                break  # keep the last configuration; its residuals tell the verdict
            conf.integrate_inplace(v, 1.0)
            if np.max(np.abs(v)) < cfg.step_tol:
                it += 1
                break
        return conf.q, it

    def _converged(self, p, targets, contact) -> bool:
        cfg, kin, d = self.cfg, self.kin, self.configuration.data
        if np.linalg.norm(d.subtree_com[kin.pelvis] - p) > cfg.com_tol_m:
            return False
        feet = np.linalg.norm(d.site_xpos[kin.foot_sites] - targets, axis=1)
        if np.any(feet[contact] > cfg.foot_tol_m) or np.any(feet[~contact] > cfg.swing_tol_m):
            return False
        pos, _ = kin.equality_rows(d)
        if pos.size and np.max(np.abs(pos)) > cfg.loop_tol_m:
            return False
        return np.linalg.norm(self.pelvis_task.compute_error(self.configuration)[3:]) <= cfg.orientation_tol_rad

    # ------------------------------------------------------------------ velocities
    def velocities(self, tr: Trajectory, qpos: np.ndarray) -> np.ndarray:
        """qvel of every knot (see the module docstring)."""
        m, kin = self.kin.model, self.kin
        k_n = tr.num_knots
        fd = np.zeros((k_n, m.nv))
        for sl in tr.mode_slices():
            a, b = sl.start, sl.stop - 1
            for k in range(a, b + 1):
                i, j = (max(k - 1, a), min(k + 1, b))
                dt = tr.t[j] - tr.t[i]
                if j > i and dt > 0:
                    mujoco.mj_differentiatePos(m, fd[k], dt, qpos[i], qpos[j])
        qvel = np.zeros_like(fd)
        for k in range(k_n):
            kin.forward(qpos[k])
            _, j_eq = kin.equality_rows()
            rows = [j_eq, kin.com_jacobian(), np.eye(m.nv)[3:6]]
            rhs = [np.zeros(j_eq.shape[0]), tr.v[k], tr.w[k]]
            for f in np.flatnonzero(tr.contact[k]):
                rows.append(kin.site_jacobian(kin.foot_sites[f]))
                rhs.append(np.zeros(3))
            a_mat, b_vec = np.vstack(rows), np.concatenate(rhs)
            # least change of the finite difference that satisfies a_mat @ qvel = b_vec (rows are
            # redundant: a rod spinning about its axis; singular values below 1e-6 are dropped)
            correction = np.linalg.lstsq(a_mat, a_mat @ fd[k] - b_vec, rcond=1e-6)[0]
            qvel[k] = fd[k] - correction
        return qvel

    # ------------------------------------------------------------------ residuals
    def residuals(self, tr: Trajectory, qpos: np.ndarray, targets: np.ndarray) -> dict[str, np.ndarray]:
        return measure_residuals(self.kin, tr, qpos, targets)


def measure_residuals(kin: Kinematics, tr: Trajectory, qpos: np.ndarray,
                      targets: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Per-knot residuals of ``qpos`` against ``tr``, measured in plain MuJoCo."""
    k_n = tr.num_knots
    out = {name: np.zeros(k_n) for name in RESIDUALS if name != "ik_iterations"}
    for k in range(k_n):
        meas = kin.measure(qpos[k])
        out["com_error_m"][k] = np.linalg.norm(meas.com - tr.p[k])
        err = np.linalg.norm(meas.feet - tr.foot_pos[k], axis=1)
        stance = tr.contact[k]
        out["foot_error_m"][k] = err[stance].max() if stance.any() else 0.0
        if targets is not None and (~stance).any():
            out["swing_foot_error_m"][k] = np.linalg.norm(meas.feet - targets[k], axis=1)[~stance].max()
        out["loop_error_m"][k] = meas.loop_error
        out["joint_margin_rad"][k] = meas.joint_margin
        out["pelvis_orientation_error_rad"][k] = _quat_angle(meas.pelvis_quat, tr.q[k])
    return out


class _ClosedChainTask(mink.EqualityConstraintTask):
    """mink's task on the connect equalities. Contacts are disabled in the IK model, so the
    constraint rows never change: the active-row mask is computed once, not every iteration."""

    def _update_active_constraints(self, configuration) -> None:
        if self._mask is None or self._mask.shape[0] != configuration.data.nefc:
            super()._update_active_constraints(configuration)


# ---------------------------------------------------------------------- small rotations
def _yaw_of(r: np.ndarray) -> float:
    return math.atan2(r[1, 0], r[0, 0])

