"""The transferability constraints of paper §IV-C, one declared term each.

A term is a dataclass whose fields are its parameters (the same dataclass is the config
schema). ``apply`` adds its rows (or variable bounds) to a :class:`Transcription`;
maneuver-independent re-checks on a solved trajectory live in :mod:`srbm.to.verify`, written
separately on purpose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional

import casadi as ca

from srbm.registry import Registry
from srbm.to import quaternion as quat
from srbm.to.transcription import FOOT_SIDE, Transcription

CONSTRAINTS: Registry[type] = Registry("constraint term")


def register(name: str):
    def decorator(cls):
        cls.term_name = name
        return CONSTRAINTS.register(name)(cls)
    return decorator


@register("leg_length")
@dataclass
class LegLength:
    """‖p_c − p_f‖ ≤ L_max for every stance foot at every knot (squared, smooth).

    ``min`` (beyond the paper, None = off): also ‖p_c − p_f‖ ≥ L_min, the shortest CoM-to-foot
    distance the robot's legs reach (measured by the full-body retargeting: conf/robot/<name>.yaml
    ``limits.leg_length_min``).
    """

    max: float
    min: Optional[float] = None

    def apply(self, nlp: Transcription, headings) -> None:
        for mv, slot, foot in nlp.stance_knots():
            rows = [ca.sumsqr(mv.get("p", k) - mv.foot(slot)) for k in range(mv.knots)]
            nlp.add_at_most(f"leg_length[{mv.mode.name}]", ca.vertcat(*rows), self.max ** 2)
            if self.min is not None:
                nlp.add_at_least(f"leg_length.min[{mv.mode.name}]", ca.vertcat(*rows), self.min ** 2)


@register("leg_cone")
@dataclass
class LegCone:
    """ψ ≤ ẑ_body · (p_c − p_f)/‖p_c − p_f‖ with ψ = cos(half-angle of the cone)."""

    max_angle_deg: float

    @property
    def psi(self) -> float:
        return math.cos(math.radians(self.max_angle_deg))

    def apply(self, nlp: Transcription, headings) -> None:
        for mv, slot, foot in nlp.stance_knots():
            rows = []
            for k in range(mv.knots):
                leg = mv.get("p", k) - mv.foot(slot)
                rows.append(ca.dot(quat.body_z_axis(mv.get("q", k)), leg) - self.psi * ca.norm_2(leg))
            nlp.add_at_least(f"leg_cone[{mv.mode.name}]", ca.vertcat(*rows), 0.0)


@register("friction_cone")
@dataclass
class FrictionCone:
    """μ² F_z² ≥ F_x² + F_y² (F_z ≥ 0 is a variable bound of every stance force).

    The paper prints μ F_z²; with μ the Coulomb coefficient the cone |F_t| ≤ μ F_z squares to
    the form used here.
    """

    mu: float

    def apply(self, nlp: Transcription, headings) -> None:
        for mv, slot, foot in nlp.stance_knots():
            rows = []
            for k in range(mv.knots):
                f = mv.force_scaled(slot, k)
                rows.append(self.mu ** 2 * f[2] ** 2 - f[0] ** 2 - f[1] ** 2)
            nlp.add_at_least(f"friction_cone[{mv.mode.name}]", ca.vertcat(*rows), 0.0)


@register("max_force")
@dataclass
class MaxForce:
    """F_x² + F_y² + F_z² ≤ F_max² per foot."""

    max: float

    def apply(self, nlp: Transcription, headings) -> None:
        limit = (self.max / nlp.robot.weight) ** 2
        for mv, slot, foot in nlp.stance_knots():
            rows = [ca.sumsqr(mv.force_scaled(slot, k)) for k in range(mv.knots)]
            nlp.add_at_most(f"max_force[{mv.mode.name}]", ca.vertcat(*rows), limit)


@register("max_yank")
@dataclass
class MaxYank:
    """|ΔF_z| ≤ Ḟ_max · h between consecutive knots (the force has no dynamics of its own).

    With ``ramp_at_contact_changes`` the force of a foot that touches down (lifts off) is
    also rate-limited against the zero force it had before (has after) -- our addition, so
    that the GRF of the reference is continuous like an actuator's.
    """

    max: float
    ramp_at_contact_changes: bool = True

    def apply(self, nlp: Transcription, headings) -> None:
        w = nlp.robot.weight
        for m, (mv, slot, foot) in enumerate(nlp.stance_knots()):
            h = mv.step
            rows = [(mv.force_scaled(slot, k + 1)[2] - mv.force_scaled(slot, k)[2]) * w - self.max * h
                    for k in range(mv.knots - 1)]
            rows += [(mv.force_scaled(slot, k)[2] - mv.force_scaled(slot, k + 1)[2]) * w - self.max * h
                     for k in range(mv.knots - 1)]
            idx = mv.index
            if self.ramp_at_contact_changes:
                before = nlp.vars[idx - 1].mode.feet if idx > 0 else None
                after = nlp.vars[idx + 1].mode.feet if idx + 1 < len(nlp.vars) else None
                if before is not None and foot not in before:
                    rows.append(mv.force_scaled(slot, 0)[2] * w - self.max * h)
                if after is not None and foot not in after:
                    rows.append(mv.force_scaled(slot, mv.knots - 1)[2] * w - self.max * h)
            nlp.add_at_most(f"max_yank[{idx}:{mv.mode.name}]", ca.vertcat(*rows), 0.0)


@register("angular_velocity")
@dataclass
class AngularVelocity:
    """|ω_i| ≤ ω_max for each body-frame component (variable bounds)."""

    max: float

    def apply(self, nlp: Transcription, headings) -> None:
        for m in range(len(nlp.vars)):
            nlp.set_bounds(nlp.state_index(m, "w"), -self.max, self.max)


@register("footstep")
@dataclass
class FootstepHalfPlanes:
    """Each stance foot lies on its own side of the two lines drawn along the mode's
    nominal heading through the CoM at touchdown and at liftoff, at least δ_min away."""

    delta_min: float

    def apply(self, nlp: Transcription, headings) -> None:
        for mv, slot, foot in nlp.stance_knots():
            m = mv.index
            lateral = ca.vertcat(-ca.sin(headings[m]), ca.cos(headings[m]))
            rows = []
            for k in (0, mv.knots - 1):
                offset = mv.foot(slot)[:2] - mv.get("p", k)[:2]
                rows.append(FOOT_SIDE[foot] * ca.dot(lateral, offset))
            nlp.add_at_least(f"footstep[{m}:{mv.mode.name}]", ca.vertcat(*rows), self.delta_min)


@register("mode_duration")
@dataclass
class ModeDuration:
    """Loose bounds on every mode's duration, taken from the maneuver's mode table."""

    scale: float = 1.0

    def apply(self, nlp: Transcription, headings) -> None:
        for mv in nlp.vars:
            lo, hi = mv.mode.duration
            nlp.set_bounds(mv.slices()["T"], lo / self.scale, hi * self.scale)


def _check_hip(term: str, hip) -> None:
    if len(hip) != 3 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in hip) or hip[1] < 0:
        raise ValueError(f"constraints.{term}.hip={list(hip)!r} must be [x, y, z] in m (the left hip, y >= 0)")


@register("leg_workspace")
@dataclass
class LegWorkspace:
    """Beyond the paper: each stance foot inside the reach of the robot's hip, in the body frame.

    With r = Rᵀ(p_f − p_c) − h the body-frame vector from the hip (h = ``hip``: the hip-roll
    joint relative to the CoM, (x, y, z) of the left hip; the right one mirrored in y),
    depth d = −r_z (how far the foot is below the hip) and s = +1 left, −1 right:

    * hip roll moves the leg in the body y-z plane: it leans sideways at most ``outward_deg``
      away from the body's midline and ``inward_deg`` toward it (asymmetric like the joint
      ranges), ``s r_y ≤ tan(outward) d`` and ``−s r_y ≤ tan(inward) d``;
    * a crouched leg cannot reach forward (hip pitch and knee at their limits): the foot is
      ahead of the hip by at most ``forward_slope (d − forward_depth)``.

    Every row is linear in r. The numbers are the robot's (conf/robot/<name>.yaml ``limits:``,
    measured with the full-body retargeting; its comments say how); ``hip`` None (a robot without
    ``limits:``): off.
    """

    hip: Optional[list[float]]
    outward_deg: Optional[float]
    inward_deg: Optional[float]
    forward_slope: Optional[float]
    forward_depth: Optional[float]

    def off(self) -> bool:
        return self.hip is None

    def __post_init__(self) -> None:
        if self.off():
            return
        _check_hip("leg_workspace", self.hip)
        for name in ("outward_deg", "inward_deg"):
            if not 0.0 <= getattr(self, name) < 90.0:
                raise ValueError(f"constraints.leg_workspace.{name}={getattr(self, name)!r} must be in [0, 90) degrees")
        if not (math.isfinite(self.forward_slope) and self.forward_slope > 0):
            raise ValueError(f"constraints.leg_workspace.forward_slope={self.forward_slope!r} must be positive")
        if not (math.isfinite(self.forward_depth) and self.forward_depth >= 0):
            raise ValueError(f"constraints.leg_workspace.forward_depth={self.forward_depth!r} must be >= 0 m")

    def rows(self, leg_body, side: float) -> list:
        """Outward, inward and forward rows (each ≥ 0 where satisfied) of a body-frame
        CoM-to-foot vector ``leg_body`` (CasADi or NumPy)."""
        hx, hy, hz = self.hip
        r_x, r_y = leg_body[0] - hx, leg_body[1] - side * hy
        depth = hz - leg_body[2]
        return [math.tan(math.radians(self.outward_deg)) * depth - side * r_y,
                math.tan(math.radians(self.inward_deg)) * depth + side * r_y,
                self.forward_slope * (depth - self.forward_depth) - r_x]

    def apply(self, nlp: Transcription, headings) -> None:
        for mv, slot, foot in nlp.stance_knots():
            rows = []
            for k in range(mv.knots):
                leg_body = quat.rotation_matrix(mv.get("q", k)).T @ (mv.foot(slot) - mv.get("p", k))
                rows += self.rows(leg_body, FOOT_SIDE[foot])
            nlp.add_at_least(f"leg_workspace[{mv.index}:{mv.mode.name}]", ca.vertcat(*rows), 0.0)


@register("hip_roll_torque")
@dataclass
class HipRollTorque:
    """Beyond the paper: the hip-roll motor can hold each stance foot's GRF.

    Everything of a leg below its hip-roll joint is distal to it, so quasi-statically the
    joint carries the moment of the foot's ground force about its axis (the body x axis
    through the hip): τ = (r × Rᵀ F)_x with r the body-frame hip-to-foot vector (``hip`` as in
    :class:`LegWorkspace`). ``|τ| ≤ max_nm`` -- a lateral GRF on a long leg (a spin jump's
    twisting push-off) is what loads it. Where a hip-yaw joint comes before the roll (the H1),
    the roll axis turns with the yaw and the body-x moment is an approximation of it.
    ``max_nm`` None (a robot without ``limits:``): off.
    """

    hip: Optional[list[float]]
    max_nm: Optional[float]

    def off(self) -> bool:
        return self.max_nm is None

    def __post_init__(self) -> None:
        if self.off():
            return
        _check_hip("hip_roll_torque", self.hip)
        if not (math.isfinite(self.max_nm) and self.max_nm > 0):
            raise ValueError(f"constraints.hip_roll_torque.max_nm={self.max_nm!r} must be a positive torque (N m)")

    def torque(self, leg_body, force_body, side: float):
        """(r × F)_x of a body-frame CoM-to-foot vector and body-frame force (CasADi or NumPy)."""
        _, hy, hz = self.hip
        r_y, r_z = leg_body[1] - side * hy, leg_body[2] - hz
        return r_y * force_body[2] - r_z * force_body[1]

    def apply(self, nlp: Transcription, headings) -> None:
        for mv, slot, foot in nlp.stance_knots():
            rows = []
            for k in range(mv.knots):
                rt = quat.rotation_matrix(mv.get("q", k)).T
                tau = self.torque(rt @ (mv.foot(slot) - mv.get("p", k)), rt @ mv.force(slot, k), FOOT_SIDE[foot])
                rows.append(tau / self.max_nm)
            nlp.add(f"hip_roll_torque[{mv.index}:{mv.mode.name}]", ca.vertcat(*rows), -1.0, 1.0)


@register("motor_torque")
@dataclass
class MotorTorque:
    """Beyond the paper: every motor of a stance leg can hold that foot's GRF.

    Quasi-statically the leg's motor torques are ``τ = G(r) F`` (body frame), ``r`` the
    hip-to-foot vector; ``G`` comes from the robot's fitted moment arms
    (:class:`srbm.leg_torque.LegTorqueFit`, ``fit``: ``conf/robot/leg_torque/<robot>.yaml``, made
    from the full-body statics by ``python -m srbm.fullbody.leg_torque_fit``). Each bounded motor
    gets ``|τ_j| ≤ max_ratio · limit_j``; ``max_ratio`` < 1 leaves room for the fit's error and
    the massless-leg model, and ``motors`` (left-leg names; None: all) picks which. ``max_ratio``
    None (a robot without ``limits:``): off.
    """

    # the robot's fit (robot.leg_torque) or None; typed Any because the interpolated node is a
    # LegTorqueFit structured config, which OmegaConf will not assign to a dict field (--cfg job --resolve)
    fit: Any
    max_ratio: Optional[float] = 0.9
    # a list of names or None; typed Any because OmegaConf 2.3 resolves an interpolation merged into
    # an Optional[list] field whose default is None at once (the YAML reads ${robot.limits.torque_motors},
    # which does not exist yet while the constraints are composed): checked here instead
    motors: Any = None

    def off(self) -> bool:
        return self.max_ratio is None

    def __post_init__(self) -> None:
        if self.off():
            return
        if not (math.isfinite(self.max_ratio) and 0 < self.max_ratio <= 1.5):
            raise ValueError(f"constraints.motor_torque.max_ratio={self.max_ratio!r} must be in (0, 1.5]")
        if self.motors is not None and not (isinstance(self.motors, (list, tuple))
                                            and all(isinstance(m, str) for m in self.motors)):
            raise ValueError(f"constraints.motor_torque.motors={self.motors!r} must be a list of motor names or null")
        fit = self.leg_fit()
        unknown = [m for m in (self.motors or []) if m not in fit.motors]
        if unknown:
            raise ValueError(f"constraints.motor_torque.motors: {unknown} are not motors of the fit "
                             f"(it has {fit.motors})")

    def leg_fit(self):
        from srbm.leg_torque import LegTorqueFit

        if not self.fit:
            raise ValueError("constraints.motor_torque.fit is empty: the robot config has no leg_torque fit "
                             "(make one with python -m srbm.fullbody.leg_torque_fit)")
        return LegTorqueFit.from_config(self.fit)

    def apply(self, nlp: Transcription, headings) -> None:
        fit = self.leg_fit()
        chosen = [i for i, m in enumerate(fit.motors) if self.motors is None or m in self.motors]
        hip = ca.DM(fit.hip)
        for mv, slot, foot in nlp.stance_knots():
            side = FOOT_SIDE[foot]
            hip_side = hip * ca.DM([1.0, side, 1.0])
            rows = []
            for k in range(mv.knots):
                rt = quat.rotation_matrix(mv.get("q", k)).T
                r = rt @ (mv.foot(slot) - mv.get("p", k)) - hip_side
                tau = fit.torques([r[0], r[1], r[2]], rt @ mv.force(slot, k), side, atan2=ca.atan2, sqrt=ca.sqrt)
                rows += [tau[j] / (self.max_ratio * fit.limit_nm[j]) for j in chosen]
            nlp.add(f"motor_torque[{mv.index}:{mv.mode.name}]", ca.vertcat(*rows), -1.0, 1.0)


def heading_axis(r):
    """The body x axis in the ground plane, (R_00, R_10) of a rotation matrix (CasADi or NumPy)."""
    return r[0, 0], r[1, 0]


@register("stance_yaw")
@dataclass
class StanceYaw:
    """Beyond the paper: a planted foot does not twist on the ground.

    While a foot is in stance the body's heading stays within ``max_deg`` of its heading at that
    foot's touch-down (the first knot of the foot's contact, across modes): the hip-yaw joint
    alone turns the body over a planted foot, and it has a range. With h the body x axis in the
    ground plane, ``|h_td × h_k| ≤ tan(max) (h_td · h_k)``: exactly |Δψ| ≤ max for |Δψ| < 90°,
    polynomial in the quaternions. ``max_deg`` None (a robot without ``limits:``): off.
    """

    max_deg: Optional[float]

    def off(self) -> bool:
        return self.max_deg is None

    def __post_init__(self) -> None:
        if self.off():
            return
        if not (math.isfinite(self.max_deg) and 0.0 < self.max_deg < 90.0):
            raise ValueError(f"constraints.stance_yaw.max_deg={self.max_deg!r} must be in (0, 90) degrees")

    def apply(self, nlp: Transcription, headings) -> None:
        tan_max = math.tan(math.radians(self.max_deg))
        touchdown: dict[int, tuple] = {}
        previous: tuple = ()
        for mv in nlp.vars:
            rows = []
            axes = [heading_axis(quat.rotation_matrix(mv.get("q", k))) for k in range(mv.knots)] if mv.mode.feet else []
            for foot in mv.mode.feet:
                first = 0
                if foot not in previous:
                    touchdown[foot] = axes[0]
                    first = 1
                hx, hy = touchdown[foot]
                for kx, ky in axes[first:]:
                    cross, dot = hx * ky - hy * kx, hx * kx + hy * ky
                    rows += [tan_max * dot - cross, tan_max * dot + cross]
            previous = tuple(mv.mode.feet)
            if rows:
                nlp.add_at_least(f"stance_yaw[{mv.index}:{mv.mode.name}]", ca.vertcat(*rows), 0.0)


def split_terms(constraints_cfg) -> tuple[list, list[str]]:
    """``(terms, off)``: the instantiated terms of a config mapping ``name -> {term, **params}``
    that apply, and the names of those that are off (a beyond-the-paper term whose robot
    numbers, ``robot.limits``, are absent). Each term is built once."""
    terms = _instantiate(constraints_cfg)
    return [t for t in terms if not _is_off(t)], [t.term_name for t in terms if _is_off(t)]


def off_terms(constraints_cfg) -> list[str]:
    """The terms of ``constraints_cfg`` that are off: the robot has no numbers for them."""
    return split_terms(constraints_cfg)[1]


def _is_off(term) -> bool:
    return bool(getattr(term, "off", lambda: False)())


def _instantiate(constraints_cfg) -> list:
    terms = []
    for key, spec in constraints_cfg.items():
        spec = dict(spec)
        name = spec.pop("term", key)
        cls = CONSTRAINTS.get(name)
        try:
            terms.append(cls(**spec))
        except TypeError as exc:
            raise ValueError(f"constraint {key!r}: {exc}") from None
    return terms

