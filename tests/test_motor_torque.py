"""The torque-aware TO (issue 26): the legs' fitted moment arms, the motor_torque term and
stance_yaw (the body turns over a planted foot only as far as the hip-yaw range).

Checked against what the term does not compute itself: the exact statics of the Cassie model
(srbm.fullbody.statics, the verdict's own torques) on poses the fit never saw, both legs; the
full-body verdict on solved trajectories; the independent NumPy re-check in srbm.to.verify.
"""

import dataclasses
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml

from srbm.fullbody import kinematics_verdict
from srbm.fullbody.leg_torque_fit import other_foot, random_offsets, sample_moment_arms
from srbm.leg_torque import LegTorqueFit
from srbm.to.verify import verify

REPO = Path(__file__).resolve().parents[1]
FIT_FILE = REPO / "conf" / "robot" / "leg_torque" / "cassie.yaml"
SPIN_180 = ("maneuver=spin_jump", "height=1.0", "yaw=180")
WITHOUT = ("~constraints.motor_torque", "~constraints.stance_yaw")   # the TO before issue 26


@pytest.fixture(scope="module")
def fit():
    return LegTorqueFit.from_config(yaml.safe_load(FIT_FILE.read_text()))


def test_the_config_carries_the_fit_and_the_term(compose, fit):
    cfg = compose()
    assert "motor_torque" in cfg.constraints
    assert cfg.constraints.motor_torque.fit.coefficients == cfg.robot.leg_torque.coefficients
    assert list(cfg.robot.leg_torque.hip) == list(cfg.constraints.leg_workspace.hip)
    assert fit.motors == ["left-hip-roll", "left-hip-yaw", "left-hip-pitch", "left-knee", "left-foot"]


def test_fit_matches_the_exact_statics_on_unseen_poses_of_both_legs(fit, retargeter, model):
    """Poses drawn afresh (another seed than the generator's), the IK's, the statics exact: the
    fitted torque of a 1 kN force in any direction is within the accuracy the file states (plus
    1 % of the limit for the smaller sample), on the left leg and, mirrored, on the right."""
    stated = np.array(fit.accuracy["max_error_fraction_of_limit"])
    offsets = random_offsets(60, np.random.default_rng(123))
    s = sample_moment_arms(retargeter, fit.hip, offsets, other_foot(offsets, fit.source["other_foot"][0]))
    ok = (s["reach_m"] <= 1e-3) & (s["joint_margin_rad"] >= 0)
    assert ok.sum() >= 25
    pred = np.array([fit.moment_arms(r, 1.0) for r in offsets[ok]], float)
    err = np.linalg.norm(pred - s["G"][ok], axis=2).max(axis=0) * 1000.0 / np.array(fit.limit_nm)
    assert np.all(err <= stated + 0.01), (err, stated)
    # the comparison has teeth: the same fit asked 5 cm off in leg length misses the knee by far more
    off = np.array([fit.moment_arms(r * (1 - 0.05 / np.linalg.norm(r)), 1.0) for r in offsets[ok]], float)
    knee_off = np.linalg.norm(off[:, 3] - s["G"][ok][:, 3], axis=1).max() * 1000.0 / fit.limit_nm[3]
    assert knee_off > 3 * stated[3], knee_off


def test_right_leg_is_the_mirror_image(fit, retargeter):
    """The same statics for the right leg (feet swapped by mirroring the poses): the fit, asked
    with side = -1, gives the right motors' torque magnitudes within the stated accuracy."""
    from srbm.fullbody.statics import Statics
    from srbm.trajectory import Trajectory

    kin = retargeter.kin
    offsets = random_offsets(30, np.random.default_rng(7))
    hip = np.array(fit.hip)
    com = np.array([0.0, 0.0, 1.5])
    k = len(offsets)
    feet = np.zeros((k, 2, 3))
    feet[:, 1] = com + hip * [1, -1, 1] + offsets * [1, -1, 1]          # right foot: the mirrored offsets
    feet[:, 0] = com + hip + other_foot(offsets, fit.source["other_foot"][0]) * [1, -1, 1]
    tr = Trajectory(t=np.arange(k) * 0.01, p=np.tile(com, (k, 1)), q=np.tile([1.0, 0, 0, 0], (k, 1)),
                    v=np.zeros((k, 3)), w=np.zeros((k, 3)), contact=np.ones((k, 2), bool), foot_pos=feet,
                    foot_force=np.zeros((k, 2, 3)), mode_index=np.zeros(k, int), modes=["double_stance"],
                    mass=kin.mass, inertia=np.eye(3))
    retargeter.cfg.predict = False
    try:
        motion = retargeter.run(tr)
    finally:
        retargeter.cfg.predict = True
    statics = Statics(kin)
    rng = np.random.default_rng(1)
    compared = 0
    for i in range(k):
        if motion.residuals["foot_error_m"][i] > 1e-3 or motion.residuals["joint_margin_rad"][i] < 0:
            continue
        force = rng.normal(size=3) * [150, 150, 0] + [0, 0, 600]
        forces = np.zeros((2, 3))
        forces[1] = force
        tau, _ = statics.torques(motion.qpos[i], forces, np.array([False, True]))
        exact = np.abs(tau[5:]) / kin.torque_limit[5:]
        fitted = fit.ratios(offsets[i] * [1, -1, 1], force, -1.0)
        np.testing.assert_allclose(fitted, exact, atol=0.06)
        compared += 1
    assert compared >= 12


def test_casadi_and_numpy_evaluations_agree(fit):
    r, f = ca.SX.sym("r", 3), ca.SX.sym("f", 3)
    for side in (1.0, -1.0):
        tau = ca.Function("tau", [r, f], [ca.vertcat(*fit.torques([r[0], r[1], r[2]], f, side,
                                                                 atan2=ca.atan2, sqrt=ca.sqrt))])
        point, force = np.array([0.05, side * 0.03, -0.8]), np.array([40.0, -side * 25.0, 500.0])
        numeric = np.array(fit.torques(point, force, side), float)
        np.testing.assert_allclose(np.array(tau(point, force)).ravel(), numeric, rtol=1e-10, atol=1e-9)


def test_spin_jump_180_is_feasible_with_the_term_and_refused_without(solve, retargeter, model):
    """The issue's case: spin_jump height=1.0 yaw=180 converged without the term and then the
    verdict refused it (a knee past its limit); with the terms the verdict accepts it (every
    motor within its limit; 0.91x measured), the CoM well inside its tolerance and both hip yaws
    off their limits through the take-off, and the re-check finds the terms' bounds held. Before,
    the body wound up 25 deg on planted feet, both hip yaws on their limits, where the CoM was missed."""
    ours, before = solve(*SPIN_180), solve(*SPIN_180, *WITHOUT)
    checks = verify(ours)
    assert checks["motor_torque"] <= 1e-6 and checks["stance_yaw"] <= 1e-6, checks
    motion = retargeter.run(ours)
    accepted = kinematics_verdict(motion, ours, model)
    refused = kinematics_verdict(retargeter.run(before), before, model)
    assert accepted["feasible"] and accepted["max_torque_ratio"] <= 1.0, accepted
    assert accepted["max_com_error_m"] <= 0.0025, accepted   # half the tolerance: no pose pinned at a limit
    hip_yaw = [model.jnt_qposadr[model.joint(f"{side}-hip-yaw").id] for side in ("left", "right")]
    take_off = ours.mode_index == 0
    assert np.degrees(np.abs(motion.qpos[take_off][:, hip_yaw]).max()) < 22.5 - 1.0   # the range: +-22.5
    assert not refused["feasible"] and refused["max_torque_ratio"] > 1.0 and "knee" in refused["reason"], refused
    judged = verify(dataclasses.replace(before, meta=dict(before.meta, constraints=ours.meta["constraints"])))
    assert judged["motor_torque"] > 0.05 and judged["stance_yaw"] > np.radians(5.0), judged


def _turning_on_planted_feet(yaw_deg, contact, pitch_deg=10.0):
    """A body pitched ``pitch_deg`` turning through ``yaw_deg`` (per knot) with the given contacts."""
    from srbm import rotations
    from srbm.trajectory import Trajectory

    yaw, pitch = np.radians(yaw_deg), np.radians(pitch_deg)
    k = len(yaw)
    q = np.array([rotations.mul([np.cos(a / 2), 0, 0, np.sin(a / 2)], [np.cos(pitch / 2), 0, np.sin(pitch / 2), 0])
                  for a in yaw])
    return Trajectory(t=np.arange(k) * 0.02, p=np.tile([0.0, 0.0, 1.0], (k, 1)), q=q, v=np.zeros((k, 3)),
                      w=np.zeros((k, 3)), contact=np.array(contact, bool), foot_pos=np.zeros((k, 2, 3)),
                      foot_force=np.zeros((k, 2, 3)), mode_index=np.zeros(k, int), modes=["double_stance"],
                      mass=30.0, inertia=np.eye(3), meta={"constraints": {"stance_yaw": {"max_deg": 15.0}}})


def test_stance_yaw_recheck_and_term_against_closed_form():
    """A pitched body turning 0 -> 23 deg on the left foot, a flight, then 24 -> 45 deg on both
    feet: the re-check measures the turn from each touch-down (23 and 21 deg, so 8 deg over 15),
    and the term's CasADi rows, asked on the same quaternions, are >= 0 exactly where the turn
    since touch-down is <= 15 deg."""
    from types import SimpleNamespace

    from srbm.to.constraints import StanceYaw
    from srbm.to.verify import check_transferability

    yaw = np.concatenate([np.linspace(0, 23, 9), [30, 24], np.linspace(24, 45, 9)])
    contact = [[1, 0]] * 9 + [[0, 0]] * 2 + [[1, 1]] * 9
    tr = _turning_on_planted_feet(yaw, contact)
    assert check_transferability(tr)["stance_yaw"] == pytest.approx(np.radians(23 - 15), abs=1e-9)
    tr.meta["constraints"]["stance_yaw"]["max_deg"] = 25.0
    assert check_transferability(tr)["stance_yaw"] == 0.0

    modes = [(range(0, 9), (0,)), (range(9, 11), ()), (range(11, 20), (0, 1))]
    rows = {}
    nlp = SimpleNamespace(vars=[SimpleNamespace(index=m, knots=len(ks), mode=SimpleNamespace(name=f"m{m}", feet=feet),
                                                get=lambda name, k, ks=ks: ca.DM(tr.q[ks[k]]))
                                for m, (ks, feet) in enumerate(modes)],
                          add_at_least=lambda name, expr, lo: rows.setdefault(name, np.array(ca.evalf(expr)).ravel()))
    StanceYaw(max_deg=15.0).apply(nlp, None)
    stance_one = rows["stance_yaw[0:m0]"].reshape(-1, 2).min(axis=1)     # knots 1..8 of the first stance
    np.testing.assert_array_equal(stance_one >= 0, yaw[1:9] <= 15 + 1e-9)
    both = rows["stance_yaw[2:m2]"].reshape(2, -1, 2).min(axis=2)         # each foot, knots 1..8
    np.testing.assert_array_equal(both >= 0, np.tile(yaw[12:20] - 24 <= 15 + 1e-9, (2, 1)))
    assert "stance_yaw[1:m1]" not in rows
