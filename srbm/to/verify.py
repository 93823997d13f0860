"""Re-check a solved Trajectory against every constraint it was given -- in plain NumPy.

This module does not import the NLP code: it reads the trajectory's arrays and the settings
stored in ``traj.meta`` (constraint terms, segments, heading schedule, duration bounds) and
re-derives each condition from the paper's formulas. ``verify(traj)`` returns the largest
violation per named check (0 where it holds); ``assert_feasible`` raises listing failures.

Here live the generic checks (structure, dynamics, transferability terms); each maneuver kind's
own constraints are re-checked by the check registered beside its definition
(``srbm/to/maneuvers/<kind>_check.py``), and a kind without one is an error.
"""

from __future__ import annotations

import math

import numpy as np

from srbm import rotations
from srbm.to.maneuvers.checking import abs_max as _abs, check_maneuver, positive_part as _pos
from srbm.trajectory import Trajectory

SIDE = {0: 1.0, 1: -1.0}
MODE_CONTACTS = {"flight": (False, False), "stance_left": (True, False),
                 "stance_right": (False, True), "double_stance": (True, True)}


# ----------------------------------------------------------------------- generic checks
def check_dynamics(tr: Trajectory) -> dict[str, float]:
    """Trapezoidal translation/ω and the Cayley attitude step, knot to knot, per mode."""
    J = tr.inertia
    Jinv = np.linalg.inv(J)
    g = np.array([0.0, 0.0, -tr.gravity])
    worst = {"dynamics.position": 0.0, "dynamics.velocity": 0.0, "dynamics.attitude": 0.0,
             "dynamics.angular_velocity": 0.0}

    def accelerations(k):
        total = tr.foot_force[k].sum(axis=0)
        torque_world = sum(np.cross(tr.foot_pos[k, f] - tr.p[k], tr.foot_force[k, f])
                           for f in range(2) if tr.contact[k, f])
        torque_body = rotations.to_matrix(tr.q[k]).T @ np.asarray(torque_world if np.ndim(torque_world) else np.zeros(3))
        w = tr.w[k]
        return g + total / tr.mass, Jinv @ (torque_body - np.cross(w, J @ w))

    for sl in tr.mode_slices():
        ks = range(sl.start, sl.stop)
        acc = {k: accelerations(k) for k in ks}
        for k in range(sl.start, sl.stop - 1):
            h = tr.t[k + 1] - tr.t[k]
            (a0, al0), (a1, al1) = acc[k], acc[k + 1]
            worst["dynamics.position"] = max(worst["dynamics.position"], _abs(tr.p[k + 1] - tr.p[k] - h / 2 * (tr.v[k] + tr.v[k + 1])))
            worst["dynamics.velocity"] = max(worst["dynamics.velocity"], _abs(tr.v[k + 1] - tr.v[k] - h / 2 * (a0 + a1)))
            worst["dynamics.angular_velocity"] = max(worst["dynamics.angular_velocity"], _abs(tr.w[k + 1] - tr.w[k] - h / 2 * (al0 + al1)))
            gvec = h / 4 * (tr.w[k] + tr.w[k + 1])
            step = np.concatenate([[1.0], gvec]) / math.sqrt(1.0 + gvec @ gvec)
            worst["dynamics.attitude"] = max(worst["dynamics.attitude"], _abs(tr.q[k + 1] - rotations.mul(tr.q[k], step)))
    return worst


def check_structure(tr: Trajectory) -> dict[str, float]:
    out = {"unit_quaternion": _abs(np.linalg.norm(tr.q, axis=1) - 1.0)}
    slices = tr.mode_slices()
    cont = 0.0
    for a, b in zip(slices[:-1], slices[1:]):
        ia, ib = a.stop - 1, b.start
        cont = max(cont, _abs(tr.t[ia] - tr.t[ib]), _abs(tr.p[ia] - tr.p[ib]), _abs(tr.q[ia] - tr.q[ib]),
                   _abs(tr.v[ia] - tr.v[ib]), _abs(tr.w[ia] - tr.w[ib]))
    out["continuity"] = cont
    contact_err = flight_force = ground = sliding = 0.0
    for m, sl in enumerate(slices):
        name = tr.modes[tr.mode_index[sl.start]]
        expected = np.array(MODE_CONTACTS[name])
        contact_err = max(contact_err, float(np.any(tr.contact[sl] != expected[None, :])))
        for f in range(2):
            if expected[f]:
                ground = max(ground, _abs(tr.foot_pos[sl, f, 2]))
                sliding = max(sliding, _abs(tr.foot_pos[sl, f] - tr.foot_pos[sl.start, f]))
            else:
                flight_force = max(flight_force, _abs(tr.foot_force[sl, f]))
    out.update({"contact_sequence": contact_err, "no_force_without_contact": flight_force,
                "feet_on_ground": ground, "no_sliding": sliding})
    return out


def check_transferability(tr: Trajectory) -> dict[str, float]:
    cfg = tr.meta.get("constraints", {})
    out: dict[str, float] = {}
    stance = [(k, f) for k in range(tr.num_knots) for f in range(2) if tr.contact[k, f]]
    legs = np.array([tr.p[k] - tr.foot_pos[k, f] for k, f in stance]).reshape(-1, 3)
    forces = np.array([tr.foot_force[k, f] for k, f in stance]).reshape(-1, 3)
    if "leg_length" in cfg:
        out["leg_length"] = _pos(np.linalg.norm(legs, axis=1) ** 2 - cfg["leg_length"]["max"] ** 2)
        if cfg["leg_length"].get("min") is not None:
            out["leg_length.min"] = _pos(cfg["leg_length"]["min"] ** 2 - np.linalg.norm(legs, axis=1) ** 2)
    if "leg_cone" in cfg:
        psi = math.cos(math.radians(cfg["leg_cone"]["max_angle_deg"]))
        zs = np.array([rotations.to_matrix(tr.q[k])[:, 2] for k, f in stance]).reshape(-1, 3)
        out["leg_cone"] = _pos(psi * np.linalg.norm(legs, axis=1) - np.sum(zs * legs, axis=1))
    weight = tr.mass * tr.gravity
    out["unilateral_force"] = _pos(-forces[:, 2] / weight) if forces.size else 0.0
    if "friction_cone" in cfg:
        mu = cfg["friction_cone"]["mu"]
        fs = forces / weight
        out["friction_cone"] = _pos(fs[:, 0] ** 2 + fs[:, 1] ** 2 - mu ** 2 * fs[:, 2] ** 2) if fs.size else 0.0
    if "max_force" in cfg:
        out["max_force"] = _pos((np.sum(forces ** 2, axis=1) - cfg["max_force"]["max"] ** 2) / weight ** 2) if forces.size else 0.0
    if "max_yank" in cfg:
        out["max_yank"] = _yank(tr, cfg["max_yank"])
    if "angular_velocity" in cfg:
        out["angular_velocity"] = _pos(np.abs(tr.w) - cfg["angular_velocity"]["max"])
    if "footstep" in cfg:
        out["footstep"] = _footstep(tr, cfg["footstep"]["delta_min"])
    if "leg_workspace" in cfg:
        out["leg_workspace"] = _leg_workspace(tr, stance, cfg["leg_workspace"])
    if "hip_roll_torque" in cfg:
        out["hip_roll_torque"] = _hip_roll_torque(tr, stance, cfg["hip_roll_torque"])
    if "motor_torque" in cfg:
        out["motor_torque"] = _motor_torque(tr, stance, cfg["motor_torque"])
    if "stance_yaw" in cfg:
        out["stance_yaw"] = _stance_yaw(tr, cfg["stance_yaw"]["max_deg"])
    if "mode_duration" in cfg and "mode_duration_bounds" in tr.meta:
        scale = cfg["mode_duration"].get("scale", 1.0)
        d = tr.mode_durations()
        lo = np.array([b[0] for b in tr.meta["mode_duration_bounds"]]) / scale
        hi = np.array([b[1] for b in tr.meta["mode_duration_bounds"]]) * scale
        out["mode_duration"] = max(_pos(lo - d), _pos(d - hi))
    return out


def _yank(tr: Trajectory, cfg) -> float:
    """|ΔF_z| / h ≤ Ḟ_max inside each stance, and from/to zero at contact changes."""
    worst = 0.0
    slices = tr.mode_slices()
    for m, sl in enumerate(slices):
        h = (tr.t[sl.stop - 1] - tr.t[sl.start]) / (sl.stop - sl.start - 1)
        for f in range(2):
            if not tr.contact[sl.start, f]:
                continue
            fz = tr.foot_force[sl, f, 2]
            worst = max(worst, _pos(np.abs(np.diff(fz)) - cfg["max"] * h))
            if cfg.get("ramp_at_contact_changes", False):
                if m > 0 and not tr.contact[slices[m - 1].start, f]:
                    worst = max(worst, _pos(fz[0] - cfg["max"] * h))
                if m + 1 < len(slices) and not tr.contact[slices[m + 1].start, f]:
                    worst = max(worst, _pos(fz[-1] - cfg["max"] * h))
    return worst / (tr.mass * tr.gravity)


def _footstep(tr: Trajectory, delta_min: float) -> float:
    headings = tr.meta["mode_headings"]
    worst = 0.0
    for m, sl in enumerate(tr.mode_slices()):
        lateral = np.array([-math.sin(headings[m]), math.cos(headings[m])])
        for f in range(2):
            if not tr.contact[sl.start, f]:
                continue
            for k in (sl.start, sl.stop - 1):
                d = SIDE[f] * lateral @ (tr.foot_pos[k, f, :2] - tr.p[k, :2])
                worst = max(worst, delta_min - d)
    return max(0.0, worst)


def _hip_frame(tr: Trajectory, k: int, f: int, hip) -> np.ndarray:
    """Body-frame vector from stance foot f's hip-roll joint (``hip``: left, y mirrored) to the foot."""
    hip = np.array(hip, float) * np.array([1.0, SIDE[f], 1.0])
    return rotations.to_matrix(tr.q[k]).T @ (tr.foot_pos[k, f] - tr.p[k]) - hip


def _leg_workspace(tr: Trajectory, stance, cfg) -> float:
    """Largest distance (m) by which a stance foot leaves the hip's wedge (lateral angle in the
    body y-z plane, outward/inward) or crosses the crouched-leg forward limit."""
    worst = 0.0
    for k, f in stance:
        x, y, z = _hip_frame(tr, k, f, cfg["hip"])
        lateral, depth = SIDE[f] * y, -z
        worst = max(worst, lateral - math.tan(math.radians(cfg["outward_deg"])) * depth,
                    -lateral - math.tan(math.radians(cfg["inward_deg"])) * depth,
                    x - cfg["forward_slope"] * (depth - cfg["forward_depth"]))
    return worst


def _hip_roll_torque(tr: Trajectory, stance, cfg) -> float:
    """Largest |moment of a foot's GRF about its hip-roll axis (body x through the hip)| over the
    limit, minus 1 (dimensionless; 0 where every knot is within)."""
    worst = 0.0
    for k, f in stance:
        r = _hip_frame(tr, k, f, cfg["hip"])
        force = rotations.to_matrix(tr.q[k]).T @ tr.foot_force[k, f]
        worst = max(worst, abs(np.cross(r, force)[0]) / cfg["max_nm"] - 1.0)
    return worst


def _motor_torque(tr: Trajectory, stance, cfg) -> float:
    """Largest |tau_j| / (max_ratio limit_j) - 1 over the bounded motors, the torques from the
    stored moment-arm fit (srbm.leg_torque; the fit is data, evaluated here in NumPy; the exact
    statics judge the motion in the full-body verdict)."""
    from srbm.leg_torque import LegTorqueFit

    fit = LegTorqueFit.from_config(cfg["fit"])
    chosen = [j for j, m in enumerate(fit.motors) if cfg.get("motors") is None or m in cfg["motors"]]
    worst = 0.0
    for k, f in stance:
        r = _hip_frame(tr, k, f, fit.hip)
        force = rotations.to_matrix(tr.q[k]).T @ tr.foot_force[k, f]
        ratio = fit.ratios(r, force, SIDE[f])[chosen] / cfg["max_ratio"]
        worst = max(worst, float(np.max(ratio)) - 1.0)
    return worst


def _stance_yaw(tr: Trajectory, max_deg: float) -> float:
    """Largest heading change (rad) of the body past ``max_deg`` while a foot stays planted, from
    the knot where that foot's contact began."""
    heading = np.array([rotations.to_matrix(q)[:2, 0] for q in tr.q])
    worst = 0.0
    for f in range(2):
        start = None
        for k in range(tr.num_knots):
            if not tr.contact[k, f]:
                start = None
                continue
            start = k if start is None else start
            a, b = heading[start], heading[k]
            turned = abs(math.atan2(a[0] * b[1] - a[1] * b[0], a @ b))
            worst = max(worst, turned - math.radians(max_deg))
    return worst


def check_finite(tr: Trajectory) -> dict[str, float]:
    """inf where any array holds NaN or inf (every other check's ``max`` could hide a NaN)."""
    arrays = (tr.t, tr.p, tr.q, tr.v, tr.w, tr.foot_pos, tr.foot_force)
    return {"finite": 0.0 if all(np.all(np.isfinite(a)) for a in arrays) else math.inf}


def worst_violation(checks: dict[str, float]) -> float:
    """The largest violation, inf if any check is NaN (``max(0.0, nan)`` is 0.0 in Python)."""
    values = [float(v) for v in checks.values()]
    if any(not math.isfinite(v) for v in values):
        return math.inf
    return max(values, default=0.0)


def verify(tr: Trajectory) -> dict[str, float]:
    """Every check's largest violation (dimensionless or SI, 0 where satisfied)."""
    out = check_finite(tr)
    if out["finite"]:
        return out  # the formulas below would only spread the NaN
    out.update(check_structure(tr))
    out.update(check_dynamics(tr))
    out.update(check_transferability(tr))
    out.update(check_maneuver(tr))
    return out


def failures(tr: Trajectory, tol: float = 1e-6) -> dict[str, float]:
    return {k: v for k, v in verify(tr).items() if not v <= tol}


def assert_feasible(tr: Trajectory, tol: float = 1e-6) -> None:
    bad = failures(tr, tol)
    if bad:
        raise AssertionError("constraints violated: " + ", ".join(f"{k}={v:.3g}" for k, v in sorted(bad.items())))
