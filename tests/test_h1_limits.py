"""The H1's own numbers for the beyond-the-paper TO terms (issue 27; conf/robot/h1.yaml `limits:`,
conf/robot/leg_torque/h1.yaml), checked against its model as tests/test_workspace_terms.py and
tests/test_motor_torque.py check Cassie's: the hip-roll joint's place, the workspace's edges and
L_min reached by the retargeting's IK (and points past them not), the hip-roll bound against the
motor's limit, and the fitted moment arms against the exact statics on poses the fit never saw."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from srbm.fullbody import Retargeter
from srbm.fullbody.leg_torque_fit import fit_sampling, other_foot, random_offsets, sample_moment_arms
from srbm.leg_torque import LegTorqueFit
from srbm.robot_model import default_robot_model, load_model

REACH_M = 1e-3   # the measurement's criterion (conf/robot/h1.yaml): CoM and stance foot within 1 mm


@pytest.fixture(scope="module")
def h1():
    robot = default_robot_model("h1")
    model = load_model(None, robot)
    return robot, model, Retargeter(model, robot=robot)


@pytest.fixture(scope="module")
def limits(compose):
    return compose("robot=h1").robot.limits


def _reach(retargeter, hip, lefts):
    """Largest CoM/stance-foot residual (m) and joint margin (rad) of each left-foot offset from
    the hip, the pelvis upright, the right foot 0.8 m below its hip, each pose from `home`."""
    lefts = np.atleast_2d(np.asarray(lefts, float))
    s = sample_moment_arms(retargeter, hip, lefts, other_foot(lefts, "depth=0.8"), chain=False)
    return s["reach_m"], s["joint_margin_rad"]


def _off(lateral_deg, depth, x=0.0):
    return [x, depth * math.tan(math.radians(lateral_deg)), -depth]


def test_the_h1_runs_the_default_terms_with_its_own_numbers(compose, limits):
    cons = compose("robot=h1").constraints
    assert {"leg_workspace", "hip_roll_torque", "motor_torque"} <= set(cons)
    assert cons.leg_length.min == limits.leg_length_min
    assert list(cons.leg_workspace.hip) == list(limits.hip) == list(cons.hip_roll_torque.hip)
    assert cons.hip_roll_torque.max_nm == limits.hip_roll_max_nm
    fit = compose("robot=h1").robot.leg_torque
    assert list(fit.hip) == list(limits.hip) and list(cons.motor_torque.motors) == ["left_knee_joint"]
    assert set(cons.motor_torque.motors) <= set(fit.motors)


def test_hip_is_the_h1s_hip_roll_joint_relative_to_the_com(h1, limits):
    robot, model, rt = h1
    kin = rt.kin
    d = kin.forward(rt.standing)
    rot = d.xmat[kin.pelvis].reshape(3, 3)
    hip = np.array(limits.hip)
    for name, sign in zip(robot.joint_groups["hip_roll"], (1.0, -1.0)):
        j = mujoco.mj_name2id(kin.model, mujoco.mjtObj.mjOBJ_JOINT, name)
        np.testing.assert_allclose(rot.T @ (d.xanchor[j] - d.subtree_com[kin.pelvis]), hip * [1.0, sign, 1.0], atol=2e-3)
        np.testing.assert_allclose(abs(rot.T @ d.xaxis[j]), [1, 0, 0], atol=1e-6)   # about body x at `home`


def test_h1_workspace_edges_and_lmin_are_reachable_and_points_past_them_are_not(h1, limits):
    _, _, rt = h1
    out, inward, slope = limits.outward_deg, limits.inward_deg, limits.forward_slope
    hip = np.array(limits.hip)
    # the foot straight below the hip with CoM-to-foot = L_min (hip + r of length L_min)
    below = [0.0, 0.0, -math.sqrt(limits.leg_length_min ** 2 - hip[0] ** 2 - hip[1] ** 2) - hip[2]]
    edges = [_off(out, d) for d in (0.6, 0.7)] + [_off(-inward, d) for d in (0.6, 0.7, 0.8)] + \
            [_off(0.0, d, x=slope * d) for d in (0.6, 0.7)] + [below]
    reach, margin = _reach(rt, hip, edges)
    assert np.all(reach <= REACH_M) and np.all(margin >= 0.0), (reach, margin)
    beyond = [_off(out + 10.0, 0.75), _off(-(inward + 6.0), 0.55), _off(0.0, 0.7, x=0.6),
              [0.0, 0.0, below[2] + 0.08]]                          # 8 cm shallower than L_min allows
    reach, margin = _reach(rt, hip, beyond)
    assert np.all((reach > REACH_M) | (margin < 0.0)), (reach, margin)


@pytest.mark.parametrize("robot", ["cassie", "h1"])
def test_hip_roll_bound_is_the_same_share_of_each_robots_motor(compose, robot):
    """max_nm = 0.836 x the model's hip-roll limit (gear x ctrlrange, the verdict's) on both robots,
    rounded to the N m."""
    from srbm.fullbody.model import Kinematics

    description = default_robot_model(robot)
    kin = Kinematics(load_model(None, description), description)
    limit = kin.torque_limit[kin.motor_names.index(description.joint_groups["hip_roll"][0])]
    assert compose(f"robot={robot}").robot.limits.hip_roll_max_nm == pytest.approx(0.836 * limit, abs=0.5)


def test_h1_fit_matches_the_exact_statics_on_unseen_poses(compose, h1):
    """Fresh poses (not the generator's seed), the H1's IK, the exact statics: the fitted torque of
    a 1 kN force in any direction is within the file's stated accuracy (+1 % of the limit for the
    small sample), and 5 cm off in leg length it misses the knee by far more."""
    _, _, rt = h1
    fit = LegTorqueFit.from_config(compose("robot=h1").robot.leg_torque)
    assert fit.motors == list(default_robot_model("h1").motors[:5])
    stated = np.array(fit.accuracy["max_error_fraction_of_limit"])
    offsets = random_offsets(50, np.random.default_rng(321), fit_sampling(compose("robot=h1").robot.limits)["region"])
    s = sample_moment_arms(rt, fit.hip, offsets, other_foot(offsets, fit.source["other_foot"][0]), chain=False)
    ok = (s["reach_m"] <= REACH_M) & (s["joint_margin_rad"] >= 0)
    assert ok.sum() >= 20
    pred = np.array([fit.moment_arms(r, 1.0) for r in offsets[ok]], float)
    err = np.linalg.norm(pred - s["G"][ok], axis=2).max(axis=0) * 1000.0 / np.array(fit.limit_nm)
    assert np.all(err <= stated + 0.01), (err, stated)
    off = np.array([fit.moment_arms(r * (1 - 0.05 / np.linalg.norm(r)), 1.0) for r in offsets[ok]], float)
    knee_off = np.linalg.norm(off[:, 3] - s["G"][ok][:, 3], axis=1).max() * 1000.0 / fit.limit_nm[3]
    assert knee_off > 2 * stated[3], knee_off
