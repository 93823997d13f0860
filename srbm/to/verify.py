"""Re-check a solved Trajectory against every constraint it was given -- in plain NumPy.

This module does not import the NLP code: it reads the trajectory's arrays and the settings
stored in ``traj.meta`` (constraint terms, segments, heading schedule, duration bounds) and
re-derives each condition from the paper's formulas. ``verify(traj)`` returns the largest
violation per named check (0 where it holds); ``assert_feasible`` raises listing failures.
"""

from __future__ import annotations

import math

import numpy as np

from srbm.trajectory import Trajectory

SIDE = {0: 1.0, 1: -1.0}
MODE_CONTACTS = {"flight": (False, False), "stance_left": (True, False),
                 "stance_right": (False, True), "double_stance": (True, True)}


# ----------------------------------------------------------------------- numpy kinematics
def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])


def rotmat(q):
    w, x, y, z = q
    return np.array([[w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z]])


def yaw_q(yaw):
    return np.array([math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)])


def misalign(q, ref):
    return 1.0 - float(np.dot(q, ref)) ** 2


def tol_of(deg):
    return math.sin(math.radians(deg) / 2) ** 2


def _pos(x):
    return float(max(0.0, np.max(x))) if np.size(x) else 0.0


def _abs(x):
    return float(np.max(np.abs(x))) if np.size(x) else 0.0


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
        torque_body = rotmat(tr.q[k]).T @ np.asarray(torque_world if np.ndim(torque_world) else np.zeros(3))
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
            worst["dynamics.attitude"] = max(worst["dynamics.attitude"], _abs(tr.q[k + 1] - qmul(tr.q[k], step)))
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
    if "leg_cone" in cfg:
        psi = math.cos(math.radians(cfg["leg_cone"]["max_angle_deg"]))
        zs = np.array([rotmat(tr.q[k])[:, 2] for k, f in stance]).reshape(-1, 3)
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


# ----------------------------------------------------------------------- maneuver checks
def _segment_modes(tr: Trajectory):
    """Yield (segment cfg, list of mode slices, start heading) in order."""
    slices = tr.mode_slices()
    counts = [_mode_count(s) for s in tr.meta["segments"]]
    headings = tr.meta["mode_headings"]
    start, heading = 0, 0.0
    for seg, n in zip(tr.meta["segments"], counts):
        yield seg, slices[start:start + n], heading
        heading = _end_heading(seg, heading, headings[start:start + n])
        start += n


def _mode_count(seg) -> int:
    return 4 if seg["kind"] == "spin_jump" else int(seg.get("steps", 2 if seg["kind"] == "run" else 4))


def _end_heading(seg, h0, mode_headings) -> float:
    if seg["kind"] == "turn":
        return h0 + math.radians(seg["angle"])
    if seg["kind"] == "spin_jump":
        return h0 + math.radians(seg["yaw"])
    return h0


def _fwd_lat(vec, h):
    return math.cos(h) * vec[0] + math.sin(h) * vec[1], -math.sin(h) * vec[0] + math.cos(h) * vec[1]


def check_maneuver(tr: Trajectory) -> dict[str, float]:
    out: dict[str, float] = {}
    for i, (seg, slices, h0) in enumerate(_segment_modes(tr)):
        kind = seg["kind"]
        first, last = slices[0].start, slices[-1].stop - 1
        first_seg = i == 0
        tag = f"{kind}[{i}]"
        if kind == "run":
            T = tr.t[last] - tr.t[first]
            fwd, lat = _fwd_lat(tr.p[last] - tr.p[first], h0)
            out[f"{tag}.average_speed"] = abs(fwd / T - seg["speed"]) * T
            out[f"{tag}.average_lateral"] = abs(lat)
            tol = tol_of(seg.get("heading_tol_deg", 3.0))
            ends = [last] + ([first] if first_seg else [])
            out[f"{tag}.heading"] = max(_pos(misalign(tr.q[k], yaw_q(h0)) - tol) for k in ends)
            cyc = mir = 0.0
            q_inv = yaw_q(-h0)
            for sl in slices:
                a, b = sl.start, sl.stop - 1
                cyc = max(cyc, abs(tr.p[b, 2] - tr.p[a, 2]), abs(tr.v[b, 2] - tr.v[a, 2]), abs(tr.w[b, 1] - tr.w[a, 1]),
                          abs(tr.w[b, 0] + tr.w[a, 0]), abs(tr.w[b, 2] + tr.w[a, 2]))
                if seg.get("periodic_velocity", True):
                    fa, la = _fwd_lat(tr.v[a], h0)
                    fb, lb = _fwd_lat(tr.v[b], h0)
                    cyc = max(cyc, abs(fb - fa), abs(lb + la))
                qa, qb = qmul(q_inv, tr.q[a]), qmul(q_inv, tr.q[b])
                mirrored = qb * np.array([1, -1, 1, -1])
                mir = max(mir, misalign(mirrored, qa) - tol_of(seg.get("mirror_tol_deg", 2.0)))
            out[f"{tag}.cyclic"] = cyc
            out[f"{tag}.mirror"] = max(0.0, mir)
        elif kind == "turn":
            h1 = h0 + math.radians(seg["angle"])
            if first_seg:
                out[f"{tag}.start_heading"] = _pos(misalign(tr.q[first], yaw_q(h0)) - tol_of(seg.get("start_tol_deg", 3.0)))
                out[f"{tag}.start_velocity"] = _abs(tr.v[first, :2] - seg["speed"] * np.array([math.cos(h0), math.sin(h0)]))
            out[f"{tag}.end_heading"] = _pos(misalign(tr.q[last], yaw_q(h1)) - tol_of(seg.get("turn_tol_deg", 3.0)))
            out[f"{tag}.end_velocity"] = _abs(tr.v[last, :2] - seg["speed"] * np.array([math.cos(h1), math.sin(h1)]))
            out[f"{tag}.height"] = abs(tr.p[last, 2] - tr.p[first, 2])
        elif kind == "spin_jump":
            h1 = h0 + math.radians(seg["yaw"])
            lift, up, down, land = slices
            stand = seg.get("stand_height") or tr.meta.get("stand_height")
            if first_seg:
                out[f"{tag}.start_at_rest"] = max(_abs(tr.v[first]), _abs(tr.w[first]))
                out[f"{tag}.start_orientation"] = _abs(qmul(yaw_q(-h0), tr.q[first])[1:])
                if stand is not None:
                    out[f"{tag}.start_height"] = abs(tr.p[first, 2] - stand)
            out[f"{tag}.end_at_rest"] = max(_abs(tr.v[last]), _abs(tr.w[last]))
            if stand is not None:
                out[f"{tag}.end_height"] = abs(tr.p[last, 2] - stand)
            out[f"{tag}.apex"] = max(abs(tr.p[up.stop - 1, 2] - seg["height"]), abs(tr.v[up.stop - 1, 2]))
            out[f"{tag}.liftoff_orientation"] = _pos(misalign(tr.q[lift.stop - 1], yaw_q(h0)) - tol_of(seg.get("liftoff_tol_deg", 10.0)))
            out[f"{tag}.touchdown_orientation"] = _pos(misalign(tr.q[land.start], yaw_q(h1)) - tol_of(seg.get("touchdown_loose_tol_deg", 30.0)))
            out[f"{tag}.final_orientation"] = _pos(misalign(tr.q[last], yaw_q(h1)) - tol_of(seg.get("touchdown_tol_deg", 2.0)))
            dx, dy = seg.get("displacement", [0.0, 0.0])
            target = np.array([math.cos(h0) * dx - math.sin(h0) * dy, math.sin(h0) * dx + math.cos(h0) * dy])
            out[f"{tag}.displacement"] = _abs(tr.p[last, :2] - tr.p[first, :2] - target)
    return out


def verify(tr: Trajectory) -> dict[str, float]:
    """Every check's largest violation (dimensionless or SI, 0 where satisfied)."""
    out = {}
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
