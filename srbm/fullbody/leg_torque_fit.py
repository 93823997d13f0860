"""Fit a leg's moment arms ``G(r)`` (:mod:`srbm.leg_torque`) to the exact statics of the model.

``python -m srbm.fullbody.leg_torque_fit [--robot NAME] [--mjcf FILE] [--out conf/robot/leg_torque/<NAME>.yaml]``

The hip comes from the robot's config (``robot.limits.hip``, conf/robot/<NAME>.yaml), the sampled
region, grid and the other foot's pose from its ``robot.limits.torque_fit``.

1. Poses: the left foot on a grid over the leg's spherical coordinates (hip-to-foot length,
   fore-aft and sideways angle; the region of conf/constraints' leg_length, leg_cone and
   leg_workspace terms with a margin: ``robot.limits.torque_fit``), pelvis upright, each pose
   found by the retargeting's IK (mink) and kept only where the IK reaches it (CoM and feet
   within ``reach_m``, every joint in range). The grid is walked in serpentine order so that
   each pose starts from its neighbour. The right foot stands below its hip, extended (Cassie
   0.85 m, the H1 0.8 m: ``torque_fit.other_foot``; ``--other-foot mirror depth=0.6 ...`` fits over
   several poses). The
   whole-body CoM, and so the hip seen from the CoM, moves with the other leg: that error is not
   in the fit (a fit over mirrored, tucked and extended other legs is no better on the
   libraries' motions, and 4x worse on its own held-out poses) and the term's ``max_ratio``
   covers it.
2. Moment arms: in each pose the statics (:class:`srbm.fullbody.statics.Statics`) of a unit
   force along x, y and z at the left foot give the three columns of ``G`` exactly.
3. A least-squares polynomial of total degree ``degree`` per entry of ``G``; its accuracy on
   poses it was not fitted to (random points of the same region) goes into the file as the
   largest torque error at a 1 kN foot force in its worst direction, per motor, N m and as a
   fraction of the motor's limit.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from srbm.fullbody.config import RetargetConfig
from srbm.fullbody.retarget import Retargeter, measure_residuals
from srbm.fullbody.statics import Statics
from srbm.leg_torque import COORDINATES, LegTorqueFit, leg_coordinates, monomial_powers
from srbm.trajectory import Trajectory

DEFAULT_HIP = (0.039, 0.135, 0.128)           # the default robot's robot.limits.hip (conf/robot/*.yaml)
# the sampled region when none is given (hip-to-foot length m, fore-aft and sideways angle deg):
# the default robot's robot.limits.torque_fit; each robot's own is in its YAML
REGION = {"length": (0.50, 1.12), "pitch": (-50.0, 55.0), "roll": (-15.0, 21.0)}
REACH_M = 1.0e-3


def foot_offset(length: float, pitch: float, roll: float, side: float = 1.0) -> np.ndarray:
    """The hip-to-foot vector of given length and angles (rad): the inverse of leg_coordinates."""
    tp, tr = math.tan(pitch), math.tan(roll)
    depth = length / math.sqrt(1.0 + tp * tp + tr * tr)
    return np.array([depth * tp, side * depth * tr, -depth])


def grid(counts: tuple[int, int, int], region: dict = REGION) -> np.ndarray:
    """(N, 3) hip-to-foot vectors of the left foot, on the region's grid, in serpentine order."""
    axes = [np.linspace(*region["length"], counts[0]),
            np.radians(np.linspace(*region["pitch"], counts[1])),
            np.radians(np.linspace(*region["roll"], counts[2]))]
    out = []
    for i, length in enumerate(axes[0]):
        pitches = axes[1] if i % 2 == 0 else axes[1][::-1]
        for j, pitch in enumerate(pitches):
            rolls = axes[2] if (i * len(axes[1]) + j) % 2 == 0 else axes[2][::-1]
            out += [foot_offset(length, pitch, roll) for roll in rolls]
    return np.array(out)


def random_offsets(n: int, rng: np.random.Generator, region: dict = REGION) -> np.ndarray:
    lo = np.array([region["length"][0], math.radians(region["pitch"][0]), math.radians(region["roll"][0])])
    hi = np.array([region["length"][1], math.radians(region["pitch"][1]), math.radians(region["roll"][1])])
    coords = rng.uniform(lo, hi, size=(n, 3))
    return np.array([foot_offset(*c) for c in coords[np.argsort(coords[:, 0])]])


def other_foot(offsets: np.ndarray, pose: str) -> np.ndarray:
    """The right foot's hip-to-foot vectors while the left is at ``offsets``: ``mirror`` (both legs
    alike, a double-stance push-off) or a fixed depth below the hip (``depth=0.6``: a tucked swing
    leg, ``depth=0.85``: an extended one)."""
    if pose == "mirror":
        return offsets * [1.0, -1.0, 1.0]
    depth = float(pose.removeprefix("depth="))
    return np.tile([0.0, 0.0, -depth], (len(offsets), 1))


OTHER_FOOT = ("depth=0.85",)   # when none is given: the other leg extended below its hip


def fit_sampling(limits) -> dict:
    """``robot.limits.torque_fit`` as build_fit's keywords: region, counts, other_foot, chain."""
    cfg = dict(limits.get("torque_fit") or {}) if limits is not None else {}
    if not cfg:
        raise ValueError("robot.limits.torque_fit is not set: say how to sample the leg (length, pitch, roll, "
                         "grid, other_foot, chain; as the default robot's YAML does)")
    return {"region": {k: tuple(float(a) for a in cfg[k]) for k in ("length", "pitch", "roll")},
            "counts": tuple(int(n) for n in cfg["grid"]), "other_foot": tuple(cfg["other_foot"]),
            "chain": bool(cfg.get("chain", True))}


def sample_moment_arms(retargeter: Retargeter, hip, offsets: np.ndarray, right: np.ndarray | None = None,
                       *, chain: bool = True) -> dict[str, np.ndarray]:
    """IK poses with the left foot at ``offsets`` and the right at ``right`` (hip-to-foot, body frame,
    the hips at ``hip`` from the whole-body CoM; default: right foot 0.85 m below its hip) and the
    left leg's exact moment arms: ``{"G": (N, n_leg_motors, 3), "reach_m": (N,), "joint_margin_rad": (N,)}``.
    ``chain``: each pose starts from the one before (Cassie's fit); False: each from the standing
    pose (the H1's: chained, its grid reached none of the first 400 poses, which start in the
    unreachable short corner, and walked from the long end only 245 of 3168, the IK never
    recovering once a pose had put a joint on its limit; each from `home`, 2027)."""
    if not chain:
        right = other_foot(offsets, "depth=0.85") if right is None else right
        parts = [sample_moment_arms(retargeter, hip, offsets[i:i + 1], right[i:i + 1]) for i in range(len(offsets))]
        return {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}
    kin = retargeter.kin
    hip = np.asarray(hip, float)
    k = len(offsets)
    right = other_foot(offsets, "depth=0.85") if right is None else right
    com = np.array([0.0, 0.0, 1.5])
    feet = np.zeros((k, 2, 3))
    feet[:, 0] = com + hip + offsets
    feet[:, 1] = com + hip * [1.0, -1.0, 1.0] + right
    tr = Trajectory(t=np.arange(k) * 0.01, p=np.tile(com, (k, 1)), q=np.tile([1.0, 0.0, 0.0, 0.0], (k, 1)),
                    v=np.zeros((k, 3)), w=np.zeros((k, 3)), contact=np.ones((k, 2), bool), foot_pos=feet,
                    foot_force=np.zeros((k, 2, 3)), mode_index=np.zeros(k, int), modes=["double_stance"],
                    mass=kin.mass, inertia=np.eye(3))
    predict = retargeter.cfg.predict
    retargeter.cfg.predict = False     # the grid's neighbours are not a motion
    try:
        motion = retargeter.run(tr)
    finally:
        retargeter.cfg.predict = predict
    res = measure_residuals(kin, tr, motion.qpos)
    statics = Statics(kin)
    n_leg = len(kin.motor_names) // 2
    left_only = np.array([True, False])
    g = np.zeros((k, n_leg, 3))
    for i in range(k):
        for axis in range(3):
            force = np.zeros((2, 3))
            force[0, axis] = 1.0
            g[i, :, axis] = statics.torques(motion.qpos[i], force, left_only)[0][:n_leg]
    return {"G": g, "reach_m": np.maximum(res["com_error_m"], res["foot_error_m"]),
            "joint_margin_rad": res["joint_margin_rad"]}


def _design(coords: np.ndarray, degree: int, centre, scale) -> np.ndarray:
    u = (coords - centre) / scale
    return np.stack([np.prod(u ** np.array(p), axis=1) for p in monomial_powers(degree)], axis=1)


def fit_moment_arms(offsets: np.ndarray, g: np.ndarray, degree: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares coefficients (motors, 3, terms) and the coordinate centre and scale."""
    coords = np.array([leg_coordinates(r, 1.0) for r in offsets])
    centre, scale = coords.mean(axis=0), coords.std(axis=0)
    a = _design(coords, degree, centre, scale)
    w, *_ = np.linalg.lstsq(a, g.reshape(len(g), -1), rcond=None)
    return w.T.reshape(g.shape[1], 3, -1), centre, scale


def held_out_error(fit: LegTorqueFit, offsets: np.ndarray, g: np.ndarray, force_n: float = 1000.0) -> np.ndarray:
    """Per sample and motor: the largest torque error (N m) of a ``force_n`` foot force, worst direction."""
    pred = np.array([fit.moment_arms(r, 1.0) for r in offsets], float)
    return np.linalg.norm(pred - g, axis=2) * force_n


def _reachable(retargeter: Retargeter, hip, offsets: np.ndarray, poses=OTHER_FOOT, chain: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The left-foot offsets the IK reaches with each of OTHER_FOOT's right-foot poses, stacked,
    and their moment arms."""
    kept, arms = [], []
    for pose in poses:
        s = sample_moment_arms(retargeter, hip, offsets, other_foot(offsets, pose), chain=chain)
        keep = (s["reach_m"] <= REACH_M) & (s["joint_margin_rad"] >= 0.0)
        kept.append(offsets[keep])
        arms.append(s["G"][keep])
    return np.concatenate(kept), np.concatenate(arms)


def build_fit(model, *, hip=DEFAULT_HIP, degree: int = 4, counts=(24, 22, 9), check: int = 600,
              seed: int = 0, other_foot=OTHER_FOOT, mjcf: str | None = None, log=print,
              robot=None, region: dict = REGION, chain: bool = True) -> LegTorqueFit:
    retargeter = Retargeter(model, RetargetConfig(), robot=robot)
    kin = retargeter.kin
    n_leg = len(kin.motor_names) // 2
    start = time.perf_counter()
    train, g = _reachable(retargeter, hip, grid(counts, region), other_foot, chain)
    log(f"leg torque fit: {len(train)} of {len(other_foot) * int(np.prod(counts))} grid poses reachable "
        f"({time.perf_counter() - start:.1f} s)")
    coeffs, centre, scale = fit_moment_arms(train, g, degree)
    coords = np.array([leg_coordinates(r, 1.0) for r in train])
    domain = {name: [float(coords[:, i].min()), float(coords[:, i].max())] for i, name in enumerate(COORDINATES)}
    limits = [float(v) for v in kin.torque_limit[:n_leg]]
    fit = LegTorqueFit(hip=[float(v) for v in hip], motors=list(kin.motor_names[:n_leg]), limit_nm=limits,
                       degree=degree, centre=centre.tolist(), scale=scale.tolist(), coefficients=coeffs.tolist(),
                       domain=domain)
    test, g_test = _reachable(retargeter, hip, random_offsets(check, np.random.default_rng(seed), region), other_foot, chain)
    err = held_out_error(fit, test, g_test)
    worst = err.max(axis=0)
    fit.accuracy = {
        "held_out_poses": len(test),
        "force_n": 1000.0,
        "max_error_nm": [round(float(v), 3) for v in worst],
        "max_error_fraction_of_limit": [round(float(v / lim), 4) for v, lim in zip(worst, limits)],
        "p95_error_fraction_of_limit": [round(float(np.percentile(err[:, j], 95) / limits[j]), 4) for j in range(n_leg)],
    }
    fit.source = {"mjcf": Path(mjcf).name if mjcf else None, "grid": list(counts), "grid_poses": len(train), "other_foot": list(other_foot),
                  "reach_m": REACH_M, "generator": "python -m srbm.fullbody.leg_torque_fit"}
    if region != REGION:   # (the default robot's file predates the per-robot regions; its own is REGION)
        fit.source["region"] = {k: [float(a) for a in v] for k, v in region.items()}
        fit.source["generator"] += f" --robot {retargeter.kin.robot.name}"
    log(f"leg torque fit: degree {degree}, held-out error at 1 kN (fraction of limit) "
        + ", ".join(f"{m} {e:.3f}" for m, e in zip(fit.motors, fit.accuracy["max_error_fraction_of_limit"]))
        + f" ({time.perf_counter() - start:.1f} s)")
    return fit


HEADER = """\
# GENERATED by `python -m srbm.fullbody.leg_torque_fit` from the robot model: do not edit by hand.
# The left leg's quasi-static moment arms G(r) (N m of motor torque per N of foot force, body
# frame), polynomials in the hip-to-foot vector's spherical coordinates (srbm/leg_torque.py):
# length |r|, pitch atan2(r_x, -r_z), roll atan2(s r_y, -r_z). Used by the TO term motor_torque
# (conf/constraints/motor_torque.yaml). `accuracy`: errors on poses the fit never saw.
defaults:
  - /schema/robot/leg_torque@_here_
  - _self_

"""


def to_yaml(fit: LegTorqueFit) -> str:
    data = {"hip": fit.hip, "motors": fit.motors, "limit_nm": fit.limit_nm, "degree": fit.degree,
            "centre": [round(v, 9) for v in fit.centre], "scale": [round(v, 9) for v in fit.scale],
            "domain": {k: [round(a, 6) for a in v] for k, v in fit.domain.items()},
            "accuracy": fit.accuracy, "source": fit.source,
            "coefficients": [[[float(f"{c:.7g}") for c in row] for row in motor] for motor in fit.coefficients]}
    return HEADER + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=110)


def main(argv: list[str] | None = None) -> int:
    from srbm.io import atomic_write_text
    from srbm.robot_model import DEFAULT_ROBOT, default_robot_model, load_model, resolve_mjcf

    ap = argparse.ArgumentParser(prog="python -m srbm.fullbody.leg_torque_fit", description=__doc__.split("\n\n")[0])
    ap.add_argument("--robot", default=DEFAULT_ROBOT, help="conf/robot/<name>.yaml (default: %(default)s)")
    ap.add_argument("--mjcf", default=None, help="the model file (default: the robot's environment variable, "
                                                 "../shared, or MuJoCo Menagerie)")
    ap.add_argument("--out", default=None, help="default: conf/robot/leg_torque/<robot>.yaml")
    ap.add_argument("--degree", type=int, default=4)
    ap.add_argument("--other-foot", nargs="+", default=None,
                    help="the right foot's poses: mirror and/or depth=<m> below its hip (default: the robot's, "
                         "robot.limits.torque_fit.other_foot)")
    ap.add_argument("--check", type=int, default=600, help="random held-out poses")
    args = ap.parse_args(argv)
    from srbm.config import compose

    robot = default_robot_model(args.robot)
    args.out = args.out or f"conf/robot/leg_torque/{args.robot}.yaml"
    mjcf = resolve_mjcf(args.mjcf, robot)
    limits = compose([f"robot={args.robot}"]).robot.limits
    if limits is None:
        ap.error(f"{args.robot}: conf/robot/{args.robot}.yaml has no `limits:` block; the fit needs its hip "
                 "(limits.hip) and how to sample the leg (limits.torque_fit): README, 'Adding a robot'")
    hip = [float(v) for v in limits.hip]   # the robot's own (RobotLimits)
    try:
        sampling = fit_sampling(limits)
    except ValueError as exc:
        ap.error(f"{args.robot}: {exc}")
    if args.other_foot:
        sampling["other_foot"] = tuple(args.other_foot)
    fit = build_fit(load_model(args.mjcf, robot), hip=hip, degree=args.degree, check=args.check,
                    mjcf=str(mjcf) if mjcf else None, robot=robot, **sampling)
    atomic_write_text(args.out, to_yaml(fit))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
