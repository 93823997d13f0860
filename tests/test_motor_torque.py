"""The torque-aware TO (issue 26): the legs' fitted moment arms and the motor_torque term.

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
WITHOUT = ("~constraints.motor_torque",)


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
    verdict refused it (a knee past its limit); with the term the verdict accepts it, with every
    motor <= 0.95 of its limit, and the re-check finds the term's bound held."""
    ours, before = solve(*SPIN_180), solve(*SPIN_180, *WITHOUT)
    assert verify(ours)["motor_torque"] <= 1e-6
    accepted = kinematics_verdict(retargeter.run(ours), ours, model)
    refused = kinematics_verdict(retargeter.run(before), before, model)
    assert accepted["feasible"] and accepted["max_torque_ratio"] <= 0.95, accepted
    assert not refused["feasible"] and refused["max_torque_ratio"] > 1.0 and "knee" in refused["reason"], refused
    judged = dataclasses.replace(before, meta=dict(before.meta, constraints=ours.meta["constraints"]))
    assert verify(judged)["motor_torque"] > 0.05
