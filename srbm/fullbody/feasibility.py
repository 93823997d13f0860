"""The kinematics verdict: can the robot's legs and motors do what the SRBM trajectory asks?

:func:`kinematics_verdict` re-measures the retargeted configurations in plain MuJoCo (it does
not trust the residuals stored with the motion), computes the quasi-static motor torques of
every stance knot (:mod:`srbm.fullbody.statics`) and compares each quantity with its
tolerance. The first failing check, in the order of ``CHECKS``, at its worst knot gives the
one-line ``reason``.
"""

from __future__ import annotations

import numpy as np

from srbm.fullbody.config import FeasibilityTolerances
from srbm.fullbody.model import Kinematics
from srbm.fullbody.retarget import FullBodyMotion, measure_residuals
from srbm.fullbody.statics import Statics
from srbm.trajectory import Trajectory

VERDICT_KEYS = ("feasible", "max_com_error_m", "max_foot_error_m", "max_loop_error_m",
                "min_joint_margin_rad", "max_torque_ratio", "worst_knot", "reason")


def _mm(x: float) -> str:
    return f"{1000 * x:.1f} mm"


# name, per-knot array key, direction, tolerance field, summary key, message
CHECKS = (
    ("com", "com_error_m", "max", "com_m", "max_com_error_m",
     lambda v, tol: f"CoM {_mm(v)} from the SRBM CoM (tolerance {_mm(tol)})"),
    ("foot", "foot_error_m", "max", "foot_m", "max_foot_error_m",
     lambda v, tol: f"a stance foot {_mm(v)} from its stored position (tolerance {_mm(tol)})"),
    ("loop", "loop_error_m", "max", "loop_m", "max_loop_error_m",
     lambda v, tol: f"closed chains open by {_mm(v)} (tolerance {_mm(tol)})"),
    ("joints", "joint_margin_rad", "min", "joint_margin_rad", "min_joint_margin_rad",
     lambda v, tol: f"a joint {abs(v):.3f} rad beyond its range (margin needed {tol:.3f} rad)"),
    ("torque", "torque_ratio", "max", "torque_ratio", "max_torque_ratio",
     lambda v, tol: f"a motor needs {v:.2f}x its torque limit (tolerance {tol:.2f}x)"),
)


def torque_ratios(kin: Kinematics, tr: Trajectory, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per knot: the largest motor torque ratio (0 in flight) and the motor it belongs to."""
    statics = Statics(kin)
    ratio = np.zeros(tr.num_knots)
    motor = np.full(tr.num_knots, -1)
    for k in range(tr.num_knots):
        if tr.contact[k].any():
            r = statics.torque_ratios(qpos[k], tr.foot_force[k], tr.contact[k])
            motor[k] = int(np.argmax(r))
            ratio[k] = float(r[motor[k]])
    return ratio, motor


def kinematics_verdict(motion: FullBodyMotion | None, tr: Trajectory, model,
                       tol: FeasibilityTolerances | None = None, robot=None) -> dict:
    """``{feasible, max_com_error_m, max_foot_error_m, max_loop_error_m, min_joint_margin_rad,
    max_torque_ratio, worst_knot, reason}`` for ``motion`` (None: the trajectory's own qpos)."""
    tol = tol or FeasibilityTolerances()
    qpos = tr.qpos if motion is None else motion.qpos
    if qpos is None:
        raise ValueError("no full-body states to judge: retarget the trajectory first")
    qpos = np.asarray(qpos, dtype=float)
    if qpos.shape[0] != tr.num_knots:
        raise ValueError(f"the motion has {qpos.shape[0]} knots, the trajectory {tr.num_knots}")
    kin = Kinematics(model, robot)   # robot None: the default robot's description
    if qpos.shape[1] != kin.model.nq:
        raise ValueError(f"the motion's qpos has {qpos.shape[1]} entries, the model nq = {kin.model.nq}")
    per_knot = measure_residuals(kin, tr, qpos)
    per_knot["torque_ratio"], motors = torque_ratios(kin, tr, qpos)

    out: dict = {}
    failures = []   # (severity, knot, message)
    worst = (-np.inf, 0)
    for name, key, direction, tol_field, summary_key, message in CHECKS:
        values = per_knot[key]
        # a NaN (a broken trajectory or pose) counts as the worst possible value
        values = np.where(np.isnan(values), np.inf if direction == "max" else -np.inf, values)
        limit = getattr(tol, tol_field)
        k = int(np.argmax(values) if direction == "max" else np.argmin(values))
        value = float(values[k])
        out[summary_key] = value
        # how far past the tolerance, relative to it (or absolute for a zero tolerance)
        excess = (value - limit) if direction == "max" else (limit - value)
        scale = abs(limit) if limit != 0 else 1.0
        severity = excess / scale
        if severity > worst[0]:
            worst = (severity, k)
        if excess > 0:
            text = message(value, limit)
            if name == "torque":
                text = f"{kin.motor_names[motors[k]]} " + text.removeprefix("a motor ")
            failures.append((k, f"knot {k}: {text}"))
    out["feasible"] = not failures
    out["worst_knot"] = failures[0][0] if failures else int(worst[1])
    out["reason"] = failures[0][1] if failures else None
    return {key: out[key] for key in VERDICT_KEYS}
