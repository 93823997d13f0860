"""Beyond-paper terms that keep the TO inside Cassie's workspace: leg_workspace, hip_roll_torque,
leg_length.min (and, in PAPER_SET and the config errors, motor_torque and stance_yaw:
tests/test_motor_torque.py).

Checked against things the terms do not compute themselves: the Cassie model (hip position,
the quasi-static motor torques of srbm.fullbody.statics), the full-body retargeting's verdict
and the independent NumPy re-check in srbm.to.verify.
"""

import dataclasses

import mujoco
import numpy as np
import pytest

from srbm.errors import ConfigError
from srbm.fullbody import kinematics_verdict
from srbm.fullbody.statics import Statics
from srbm.tasks.maneuver_config import build_problem
from srbm.to.constraints import HipRollTorque
from srbm.to.verify import verify

PAPER_SET = ("~constraints.leg_workspace", "~constraints.hip_roll_torque", "~constraints.motor_torque",
             "constraints.leg_length.min=null")   # and, for a spin jump, ~constraints.stance_yaw
TURN = ("maneuver=turn", "speed=2.0")


def test_defaults_hold_the_terms(compose):
    cfg = compose()
    cons, lim = cfg.constraints, cfg.robot.limits
    assert "leg_workspace" in cons and "hip_roll_torque" in cons and cons.leg_length.min == 0.45
    assert list(cons.leg_workspace.hip) == list(cons.hip_roll_torque.hip)
    # the numbers are the robot's (conf/robot/cassie.yaml `limits:`), the constraint YAMLs only read them
    assert list(cons.leg_workspace.hip) == list(lim.hip) and cons.hip_roll_torque.max_nm == lim.hip_roll_max_nm == 94.0
    assert (cons.leg_workspace.outward_deg, cons.leg_workspace.inward_deg) == (lim.outward_deg, lim.inward_deg) == (18.0, 12.0)
    assert list(cons.motor_torque.motors) == ["left-knee"] and cons.motor_torque.max_ratio == 0.86
    import yaml
    from conftest import REPO
    for term in ("leg_workspace", "hip_roll_torque", "motor_torque", "leg_length", "stance_yaw"):
        body = yaml.safe_load((REPO / f"conf/constraints/{term}.yaml").read_text())[term]
        numbers = [k for k, v in body.items() if isinstance(v, (int, float, list))]
        assert not numbers, (term, numbers)   # no robot's number in a generic constraint YAML


def test_hip_is_the_models_hip_roll_joint_relative_to_the_com(compose, retargeter):
    """The configured hip = the hip-roll joint anchor minus the whole-body CoM, pelvis frame, at
    the standing pose (both legs, the right one mirrored)."""
    hip = np.array(compose().constraints.leg_workspace.hip)
    kin = retargeter.kin
    d = kin.forward(retargeter.standing)
    rot = d.xmat[kin.pelvis].reshape(3, 3)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        j = mujoco.mj_name2id(kin.model, mujoco.mjtObj.mjOBJ_JOINT, f"{side}-hip-roll")
        measured = rot.T @ (d.xanchor[j] - d.subtree_com[kin.pelvis])
        np.testing.assert_allclose(measured, hip * np.array([1.0, sign, 1.0]), atol=2e-3)
        # the joint turns about the body x axis: the plane the lateral wedge lives in
        np.testing.assert_allclose(abs(rot.T @ d.xaxis[j]), [1, 0, 0], atol=1e-6)


def test_hip_roll_torque_is_the_motor_torque_of_the_statics(compose, solve, retargeter):
    """At every stance knot of the 2 m/s turn the closed form (r × F)·axis about the model's
    hip-roll joint equals the hip-roll motor torque that srbm.fullbody.statics solves for through
    the whole leg, closed chains and springs included; the term's constant hip (the CoM moves
    in the pelvis frame with the legs) gives it within 15 % of the motor limit on this turn (the
    full-body verdict, which uses the exact statics, stays the judge)."""
    tr = solve(*TURN)
    motion = retargeter.run(tr)
    kin, statics = retargeter.kin, Statics(retargeter.kin)
    term = HipRollTorque(hip=list(compose().constraints.hip_roll_torque.hip), max_nm=112.5)
    checked = 0
    for k in range(tr.num_knots):
        for f in np.flatnonzero(tr.contact[k]):
            tau, residual = statics.torques(motion.qpos[k], tr.foot_force[k], tr.contact[k])
            name = ("left", "right")[f] + "-hip-roll"
            motor = kin.motor_names.index(name)
            d = kin.forward(motion.qpos[k])
            j = mujoco.mj_name2id(kin.model, mujoco.mjtObj.mjOBJ_JOINT, name)
            foot = d.site_xpos[kin.foot_sites[f]]
            closed = np.cross(foot - d.xanchor[j], tr.foot_force[k, f]) @ d.xaxis[j]
            assert abs(abs(tau[motor]) - abs(closed)) <= 1e-6 * max(1.0, abs(closed)) + 5e-3, (k, f)  # N m
            rot = d.xmat[kin.pelvis].reshape(3, 3)
            approx = term.torque(rot.T @ (foot - tr.p[k]), rot.T @ tr.foot_force[k, f], (1.0, -1.0)[f])
            assert abs(abs(approx) - abs(closed)) <= 0.15 * 112.5, (k, f, approx, closed)
            checked += 1
    assert checked > 20


def test_turn_is_feasible_with_the_terms_and_not_without(solve, retargeter, model):
    ours, paper = solve(*TURN), solve(*TURN, *PAPER_SET, "maneuver.min_height=null", "maneuver.max_height=null")
    checks = verify(ours)
    assert checks["leg_workspace"] <= 1e-6 and checks["hip_roll_torque"] <= 1e-6 and checks["leg_length.min"] <= 1e-6
    assert kinematics_verdict(retargeter.run(ours), ours, model)["feasible"]
    verdict = kinematics_verdict(retargeter.run(paper), paper, model)
    assert not verdict["feasible"] and verdict["max_com_error_m"] > 0.01
    # the independent re-check, given the terms' settings, finds the paper solution outside them
    judged = dataclasses.replace(paper, meta=dict(paper.meta, constraints=ours.meta["constraints"]))
    again = verify(judged)
    assert again["leg_workspace"] > 0.02          # m: the stance foot ~25° out sideways
    assert again["leg_length.min"] > 0.05         # m²: the 0.20 m crouch


@pytest.mark.parametrize("maneuver", [("maneuver=run", "speed=2.0"), ("maneuver=spin_jump", "height=1.2")])
def test_inactive_on_the_run_and_the_spin_jump(solve, maneuver):
    # the spin jump's own stance_yaw (conf/maneuver/spin_jump.yaml) binds there: both arms keep it
    tight = ("solver.ipopt.tol=1e-10",)
    ours, paper = solve(*maneuver, *tight), solve(*maneuver, *tight, *PAPER_SET)
    assert np.max(np.abs(ours.p - paper.p)) <= 1e-6
    assert np.max(np.abs(ours.foot_force - paper.foot_force)) <= 1e-3   # N


def test_spin_jump_1m_hip_roll_torque(solve, retargeter, model):
    """The 1.0 m spin jump's twisting push-off overloads the right hip roll without the term."""
    spin = ("maneuver=spin_jump", "height=1.0")
    with_term = solve(*spin)
    # both torque terms bound hip roll; stance_yaw (the spin jump's) limits the twisting wind-up
    without = solve(*spin, "~constraints.hip_roll_torque", "~constraints.motor_torque", "~constraints.stance_yaw")
    ratio_with = kinematics_verdict(retargeter.run(with_term), with_term, model)["max_torque_ratio"]
    ratio_without = kinematics_verdict(retargeter.run(without), without, model)["max_torque_ratio"]
    assert ratio_without > 1.0 > ratio_with
    judged = dataclasses.replace(without, meta=dict(without.meta, constraints=with_term.meta["constraints"]))
    assert verify(judged)["hip_roll_torque"] > 0.02


def test_five_metre_spin_jump_has_no_solution_inside_the_workspace(compose):
    """The paper's terms let IPOPT 'converge' on a 5 m jump from a 0.17 m crouch; with the leg's
    shortest length bounded the NLP itself is infeasible (the CLI exits non-zero, one line)."""
    result = build_problem(compose("maneuver=spin_jump", "height=5.0", "maneuver.knots=10")).solve()
    assert not result.converged
    paper = build_problem(compose("maneuver=spin_jump", "height=5.0", "maneuver.knots=10", *PAPER_SET,
                                  "~constraints.stance_yaw")).solve()
    assert paper.converged
    legs = [np.linalg.norm(paper.trajectory.p[k] - paper.trajectory.foot_pos[k, f])
            for k in range(paper.trajectory.num_knots) for f in range(2) if paper.trajectory.contact[k, f]]
    assert min(legs) < 0.45


def _standing_on(tr_feet_body, hip, retargeter, model):
    """Retarget a static double stance (pelvis upright, CoM 1 m up) with the feet at the given
    body-frame hip-to-foot offsets (left, right); the verdict's largest CoM/foot residual, m."""
    from srbm.trajectory import Trajectory

    k = 3
    com = np.array([0.0, 0.0, 1.0])
    hips = [np.array(hip) * [1.0, s, 1.0] for s in (1.0, -1.0)]
    feet = np.array([com + h + r for h, r in zip(hips, tr_feet_body)])
    com = com - np.array([0.0, 0.0, feet[:, 2].min()])            # feet on the ground
    feet[:, 2] -= feet[:, 2].min()
    tr = Trajectory(t=np.linspace(0, 0.1, k), p=np.tile(com, (k, 1)), q=np.tile([1.0, 0, 0, 0], (k, 1)),
                    v=np.zeros((k, 3)), w=np.zeros((k, 3)), contact=np.ones((k, 2), bool),
                    foot_pos=np.tile(feet, (k, 1, 1)), foot_force=np.tile([0.0, 0.0, 160.0], (k, 2, 1)),
                    mode_index=np.zeros(k, int), modes=["double_stance"], mass=33.3, inertia=np.eye(3))
    verdict = kinematics_verdict(retargeter.run(tr), tr, model)
    return max(verdict["max_com_error_m"], verdict["max_foot_error_m"]), verdict["min_joint_margin_rad"]


def _offset(lateral_deg, depth, x=0.0, side=1.0):
    return np.array([x, side * depth * np.tan(np.radians(lateral_deg)), -depth])


def test_workspace_edges_are_reachable_and_the_joint_limits_are_not(compose, retargeter, model):
    """The IK reaches every edge of the term's region to 1 mm with the joints in range, and misses
    points just past the hip's joints (the margins are what the YAML claims)."""
    ws = compose().constraints.leg_workspace
    hold = _offset(0.0, 0.9, side=-1.0)                 # the right foot below its hip
    edges = [_offset(ws.outward_deg, d) for d in (0.6, 0.85, 1.0)] + \
            [_offset(-ws.inward_deg, d) for d in (0.6, 0.85, 1.0)] + \
            [_offset(0.0, d, x=ws.forward_slope * (d - ws.forward_depth)) for d in (0.55, 0.65)]
    for left in edges:
        err, margin = _standing_on([left, hold], ws.hip, retargeter, model)
        assert err <= 1e-3 and margin >= 0.0, (left, err)
    beyond = [_offset(ws.outward_deg + 8.0, 0.85), _offset(-(ws.inward_deg + 6.0), 0.85),
              _offset(0.0, 0.55, x=0.2)]
    for left in beyond:
        err, _ = _standing_on([left, hold], ws.hip, retargeter, model)
        assert err > 3e-3, (left, err)


@pytest.mark.parametrize("override, words", [
    ("constraints.leg_workspace.outward_deg=95", "outward_deg"),
    ("constraints.leg_workspace.forward_slope=-1", "forward_slope"),
    ("constraints.leg_workspace.hip=[0.1,0.2]", "hip"),
    ("constraints.hip_roll_torque.max_nm=0", "max_nm"),
    ("constraints.motor_torque.max_ratio=0", "max_ratio"),
    ("constraints.motor_torque.motors=[left-elbow]", "left-elbow"),
    ("robot.leg_torque.degree=3", "coefficients"),   # the fit motor_torque reads
    ("robot.leg_torque=null", "leg_torque"),
    ("maneuver=spin_jump constraints.stance_yaw.max_deg=90", "max_deg"),
])
def test_bad_settings_are_one_line_config_errors(compose, override, words):
    overrides = override.split()
    if not any(o.startswith("maneuver=") for o in overrides):
        overrides.insert(0, "maneuver=run")
    with pytest.raises(ConfigError, match=words):
        build_problem(compose(*overrides))
