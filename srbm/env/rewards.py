"""Reward terms by name and the manager that sums them.

A reward config is a dict of declared terms ``{func, weight, params}`` (see
``conf/reward/*.yaml``; the term machinery is :mod:`srbm.env.manager`). Each term function takes the batched :class:`~srbm.env.sim.StepState`
(which carries the reference at the current time in ``state.ref``) and its ``params`` as
keywords, and returns one value in [0, 1] per robot: 1 exactly when the robot does what the term
asks. The manager skips terms of weight 0, checks every term's params against its function's
signature when it is built (a typo fails then), and returns

    reward = sum_i w_i r_i / sum_i |w_i|        (normalize: true; else sum_i w_i r_i)

with each term's contribution ``w_i r_i / sum |w|`` kept for logging (they add up to the reward).

Reference terms (paper section V; coefficients are the config weights, d(q1, q2) is the angle of
the rotation between two orientations):

* ``orientation``            r_q = exp(-scale d(q_pelvis, q_ref))
* ``com_velocity``           r_v = exp(-scale |v_a - v_a^ref|), one term per axis a of the heading
  frame (the world turned by the reference's heading, :func:`to_heading`; the world frame until a
  turn, :mod:`srbm.env.turns`, so that x stays the running direction after one)
* ``angular_momentum``       r_L = exp(-scale ||L - L^ref||), L = J w_pelvis (the paper's L = J w:
  J the SRBM inertia, w the pelvis angular velocity, pelvis frame), L^ref = J w^ref (SRBM body
  frame); ``model: whole_body`` compares MuJoCo's whole-body angular momentum instead
* ``foot_position``          r_pf = mean_feet exp(-|scale ((p_f - p_c) - (p_f - p_c)^ref)_a|), heading frame
* ``clock``                  r_clock = exp(-|F_clock|), F_clock = sum_feet (1 - c_f) force_scale
  |F_f| + c_f speed_scale |v_f| with c_f the reference's piecewise-linear contact clock, F_f the
  floor's net force on foot f, v_f the foot point's velocity
* ``foot_orientation``       mean_feet exp(-scale d(q_foot, q_foot^ref)), q_foot^ref = the
  standing foot orientation turned to the reference's heading
* ``foot_height``            mean_feet exp(-scale |z_f - z_f^des|), z^des = height 4 s (1 - s)
  over a reference swing (s its progress), 0 in stance: the swing apex is ``height``
* ``lateral_drift``          1 if |y| < deadband else exp(-|scale y|), y the CoM's offset from
  the reference path (:mod:`srbm.env.path`; the world y of a running reference's CoM)
* ``joint_velocity``         mean_joints exp(-scale |qdot_j|) (hip roll, hip yaw)

Beyond the paper (issue 23):

* ``friction_ratio``         exp(-scale sum_feet max(0, |F_xy| / F_z - limit)) over the feet carrying
  more than ``min_force`` N: a stance that asks the floor for less friction than ``limit``
  (the ratio ``srbm.bench.friction_demand`` measures); 1 in flight

Reference-free terms (periodic reward composition, Siekmann et al. 2021), on the clock phase:

* ``periodic_foot_force``    mean_feet exp(-force_scale E[I_swing,f(phase)] |F_f|)
* ``periodic_foot_speed``    mean_feet exp(-speed_scale E[I_stance,f(phase)] |v_f|)
* ``velocity_command``       exp(-scale |v_a - v_a^cmd|), v^cmd = (speed, 0, 0), heading frame
* ``upright``                exp(-scale d(q_pelvis, heading)): level, facing the heading frame's x
* ``action_rate``            exp(-scale ||a - a_prev||)
* ``commanded_heading``      exp(-scale |yaw_pelvis - heading^cmd|), the commanded heading (the
  target of the last requested turn, :mod:`srbm.env.turns`): issue 24's reference-free turn term
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

import numpy as np

from srbm import rotations as quat
from srbm.env.manager import TermManager, plain
from srbm.env.path import commanded_heading as path_commanded_heading
from srbm.env.path import lateral_offset
from srbm.env.sim import StepState
from srbm.registry import Registry

REWARD_TERMS: Registry[Callable[..., np.ndarray]] = Registry("reward term")
AXES = {"x": 0, "y": 1, "z": 2}


def _axis(axis: str) -> int:
    try:
        return AXES[axis]
    except KeyError:
        raise ValueError(f"axis must be one of x, y, z, not {axis!r}") from None


def to_heading(state: StepState, v: np.ndarray) -> np.ndarray:
    """World vectors (N, ..., 3) in each robot's heading frame (the world turned by the
    reference's heading, :mod:`srbm.env.turns`): the world frame itself before any turn."""
    if state.heading is None or not np.any(state.heading):
        return v
    return quat.rotate_z(v, -np.asarray(state.heading, float).reshape((-1,) + (1,) * (v.ndim - 2)))


# ---------------------------------------------------------------------- reference terms
@REWARD_TERMS.register("orientation")
def orientation(state: StepState, scale: float = 1.0) -> np.ndarray:
    return np.exp(-scale * quat.angle(state.pelvis_quat, state.ref["q"]))


@REWARD_TERMS.register("com_velocity")
def com_velocity(state: StepState, axis: str = "x", scale: float = 1.0) -> np.ndarray:
    a = _axis(axis)
    return np.exp(-scale * np.abs(to_heading(state, state.com_vel)[:, a] - to_heading(state, state.ref["v"])[:, a]))


@REWARD_TERMS.register("angular_momentum")
def angular_momentum(state: StepState, scale: float = 1.0, frame: str = "body", model: str = "srbm",
                     inertia: list[list[float]] | None = None) -> np.ndarray:
    """exp(-scale ||L - L_ref||) with L_ref = J w_ref the reference's (SRBM body frame).

    ``model: srbm`` (the paper's): L = J w_pelvis, J the SRBM inertia (``inertia``, else the
    reference's own J, the robot config's with which it was solved) and w_pelvis the pelvis
    angular velocity in the pelvis frame, so both sides are the same single rigid body.
    ``model: whole_body``: L = MuJoCo's angular momentum of all bodies about the CoM.
    ``frame``: compare in the body frames (``body``) or rotated to the world (``world``)."""
    if model == "srbm":
        J = np.asarray(inertia, float) if inertia is not None else state.srbm_inertia
        J = np.broadcast_to(J, (state.pelvis_angvel.shape[0], 3, 3))
        robot_body = np.einsum("nij,nj->ni", J, state.pelvis_angvel)
    elif model == "whole_body":
        robot_body = np.einsum("nji,nj->ni", state.pelvis_rot, state.angmom)   # R^T L
    else:
        raise ValueError(f"model must be srbm or whole_body, not {model!r}")
    ref = state.ref["angular_momentum"]
    if frame == "body":
        robot = robot_body
    elif frame == "world":
        robot = np.einsum("nij,nj->ni", state.pelvis_rot, robot_body)
        ref = np.einsum("nij,nj->ni", quat.to_matrix(state.ref["q"]), ref)
    else:
        raise ValueError(f"frame must be body or world, not {frame!r}")
    return np.exp(-scale * np.linalg.norm(robot - ref, axis=-1))


@REWARD_TERMS.register("foot_position")
def foot_position(state: StepState, axis: str = "x", scale: float = 20.0) -> np.ndarray:
    a = _axis(axis)
    robot = to_heading(state, state.foot_pos - state.com[:, None, :])[:, :, a]
    ref = to_heading(state, state.ref["foot_pos"] - state.ref["p"][:, None, :])[:, :, a]
    return np.exp(-np.abs(scale * (robot - ref))).mean(axis=1)


@REWARD_TERMS.register("clock")
def clock(state: StepState, force_scale: float = 0.01, speed_scale: float = 1.0) -> np.ndarray:
    c = state.ref["contact_smooth"]
    speed = np.linalg.norm(state.foot_vel, axis=-1)
    f_clock = ((1 - c) * force_scale * state.foot_force + c * speed_scale * speed).sum(axis=1)
    return np.exp(-np.abs(f_clock))


@REWARD_TERMS.register("foot_orientation")
def foot_orientation(state: StepState, scale: float = 1.0) -> np.ndarray:
    heading = quat.from_yaw(quat.yaw(state.ref["q"]))                       # (N, 4)
    target = quat.mul(heading[:, None, :], state.foot_quat_nominal[None])   # (N, 2, 4)
    return np.exp(-scale * np.abs(quat.angle(state.foot_quat, target))).mean(axis=1)


def swing_height_target(contact: np.ndarray, progress: np.ndarray, height: float) -> np.ndarray:
    """Desired foot height: a parabola of apex ``height`` over each reference swing."""
    s = np.clip(progress, 0.0, 1.0)
    return np.where(contact, 0.0, height * 4.0 * s * (1.0 - s))


@REWARD_TERMS.register("foot_height")
def foot_height(state: StepState, height: float = 0.15, scale: float = 1.0) -> np.ndarray:
    target = swing_height_target(state.ref["contact"], state.ref["swing_progress"], height)
    return np.exp(-scale * np.abs(state.foot_height - target)).mean(axis=1)


@REWARD_TERMS.register("lateral_drift")
def lateral_drift(state: StepState, deadband: float = 0.2, scale: float = 15.0) -> np.ndarray:
    y = lateral_offset(state)
    return np.where(np.abs(y) < deadband, 1.0, np.exp(-np.abs(scale * y)))


def foot_friction_ratio(force: np.ndarray, min_force: float) -> tuple[np.ndarray, np.ndarray]:
    """|F_xy| / F_z of each foot force in ``force`` (..., 3), and which feet carry more than
    ``min_force`` N upwards (the ratio is only meaningful there)."""
    force = np.asarray(force, dtype=float)
    fz = force[..., 2]
    loaded = fz > float(min_force)
    return np.linalg.norm(force[..., :2], axis=-1) / np.where(loaded, fz, 1.0), loaded


@REWARD_TERMS.register("friction_ratio")
def friction_ratio(state: StepState, limit: float = 0.2, min_force: float = 50.0, scale: float = 10.0) -> np.ndarray:
    ratio, loaded = foot_friction_ratio(state.foot_grf, min_force)
    excess = np.where(loaded, np.maximum(ratio - float(limit), 0.0), 0.0).sum(axis=1)
    return np.exp(-float(scale) * excess)


@REWARD_TERMS.register("joint_velocity")
def joint_velocity(state: StepState, joints: list[str] = (), scale: float = 1.0) -> np.ndarray:
    if not joints:
        raise ValueError("joint_velocity needs a list of joint names")
    dofs = [state.joint_dof[j] for j in joints]
    return np.exp(-scale * np.abs(state.qvel[:, dofs])).mean(axis=1)


# ---------------------------------------------------------------------- reference-free terms
def _erf(x: np.ndarray) -> np.ndarray:
    """Abramowitz & Stegun 7.1.26 (|error| < 1.5e-7)."""
    sign = np.sign(x)
    x = np.abs(x)
    t = 1.0 / (1.0 + 0.3275911 * x)
    poly = t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))))
    return sign * (1.0 - poly * np.exp(-x * x))


def _phi(x: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + _erf(x / np.sqrt(2.0)))


def expected_stance(phase: np.ndarray, start: float, fraction: float, sigma: float) -> np.ndarray:
    """E[I_stance(phase)]: the stance interval [start, start + fraction) of the unit phase
    circle with normally distributed ends of std ``sigma`` (the large-kappa limit of Siekmann et
    al.'s von Mises ends), summed over neighbouring periods."""
    phase = np.asarray(phase, float)
    if sigma <= 0:
        rel = np.mod(phase - start, 1.0)
        return (rel < fraction).astype(float)
    out = np.zeros_like(phase)
    for k in (-1.0, 0.0, 1.0):
        a = start + k
        b = start + fraction + k
        out += _phi((phase - a) / sigma) - _phi((phase - b) / sigma)
    return np.clip(out, 0.0, 1.0)


def _stance_indicators(state: StepState, offsets, fraction, sigma) -> np.ndarray:
    phase = state.ref["phase"]
    return np.stack([expected_stance(phase, float(o), fraction, sigma) for o in offsets], axis=1)


@REWARD_TERMS.register("periodic_foot_force")
def periodic_foot_force(state: StepState, offsets: list[float] = (0.0, 0.5), stance_fraction: float = 0.5,
                        sigma: float = 0.02, force_scale: float = 0.01) -> np.ndarray:
    swing = 1.0 - _stance_indicators(state, offsets, stance_fraction, sigma)
    return np.exp(-force_scale * swing * state.foot_force).mean(axis=1)


@REWARD_TERMS.register("periodic_foot_speed")
def periodic_foot_speed(state: StepState, offsets: list[float] = (0.0, 0.5), stance_fraction: float = 0.5,
                        sigma: float = 0.02, speed_scale: float = 1.0) -> np.ndarray:
    stance = _stance_indicators(state, offsets, stance_fraction, sigma)
    return np.exp(-speed_scale * stance * np.linalg.norm(state.foot_vel, axis=-1)).mean(axis=1)


@REWARD_TERMS.register("velocity_command")
def velocity_command(state: StepState, axis: str = "x", scale: float = 1.0) -> np.ndarray:
    a = _axis(axis)
    target = state.speed if a == 0 else np.zeros_like(state.speed)
    return np.exp(-scale * np.abs(to_heading(state, state.com_vel)[:, a] - target))


@REWARD_TERMS.register("upright")
def upright(state: StepState, scale: float = 1.0) -> np.ndarray:
    heading = np.zeros(state.pelvis_quat.shape[0]) if state.heading is None else np.asarray(state.heading, float)
    return np.exp(-scale * quat.angle(state.pelvis_quat, quat.from_yaw(heading)))


@REWARD_TERMS.register("commanded_heading")
def commanded_heading(state: StepState, scale: float = 1.0) -> np.ndarray:
    return np.exp(-scale * np.abs(quat.wrap_angle(quat.yaw(state.pelvis_quat) - path_commanded_heading(state))))


@REWARD_TERMS.register("action_rate")
def action_rate(state: StepState, scale: float = 1.0) -> np.ndarray:
    return np.exp(-scale * np.linalg.norm(state.action - state.prev_action, axis=-1))


# ---------------------------------------------------------------------- manager
class RewardManager(TermManager):
    """Evaluates the declared terms of a reward config (weight-0 terms are kept in
    :attr:`declared` and skipped)."""

    def __init__(self, cfg: Mapping[str, Any], robot=None) -> None:
        cfg = plain(cfg or {})
        super().__init__(cfg, REWARD_TERMS, kind="reward term", skip_zero_weight=True, default_weight=0.0,
                         robot=robot)
        self.normalize = bool(cfg.get("normalize", True))
        total = sum(abs(t.weight) for t in self.terms)
        self.scale = 1.0 / total if (self.normalize and total > 0) else 1.0

    def compute(self, state: StepState) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray]]:
        """(reward (N,), contribution of each term (N,), raw value of each term (N,))."""
        n = state.qpos.shape[0]
        reward = np.zeros(n)
        contributions, values = {}, {}
        for term in self.terms:
            value = np.asarray(term(state), dtype=float)
            value = np.where(np.isfinite(value), value, 0.0)
            values[term.name] = value
            contributions[term.name] = term.weight * self.scale * value
            reward += contributions[term.name]
        return reward, contributions, values
