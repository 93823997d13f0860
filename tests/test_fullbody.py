"""Full-body retargeting (srbm.fullbody): re-simulated in plain MuJoCo, independently of the IK.

Every check here recomputes what it judges from qpos with a fresh MjData of a freshly loaded
model (subtree CoM, site positions, equality rows of efc_pos, joint ranges), not from the
residuals the retargeting stored.
"""

import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import pytest

from srbm.robot_model import load_model
from srbm.fullbody import (FeasibilityTolerances, Retargeter, fullbody_config, kinematics_verdict,
                           register_fullbody_schemas)
from srbm.library import blend
from srbm.looped_reference import LoopedReference
from srbm.tasks.maneuver_config import build_problem
from srbm.to.verify import failures, verify
from srbm.trajectory import Trajectory

KNOTS = 10
# The retargeting measured Cassie's reach: CoM-to-foot at most ~0.98-0.99 m (knee and tarsus at
# their limits), so the default L_max = 1.0 m leaves the 1.2 m spin jump's push-off 7 mm out of
# reach. Until conf/robot/cassie.yaml adopts it, the feasible cases are solved with 0.98 m.
REACH = "robot.leg_length_max=0.98"
SPIN = ("maneuver=spin_jump", "height=1.2", REACH)
RUN = ("maneuver=run", "speed=2.0", REACH)


@pytest.fixture(scope="module")
def model(cassie_mjcf):
    return load_model(cassie_mjcf)


@pytest.fixture(scope="module")
def fullbody(compose):
    from hydra import compose as hydra_compose, initialize_config_dir
    from hydra.core.config_store import ConfigStore
    from hydra.core.global_hydra import GlobalHydra

    register_fullbody_schemas(ConfigStore.instance())   # the compose fixture registered the app's
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(Path(__file__).resolve().parents[1] / "conf"), version_base="1.3"):
        cfg = hydra_compose(config_name="fullbody/default")
    GlobalHydra.instance().clear()
    return fullbody_config(cfg.fullbody)


@pytest.fixture(scope="module")
def retargeter(model, fullbody):
    return Retargeter(model, fullbody.retarget)


@pytest.fixture(scope="module")
def solved(compose):
    cache = {}

    def _solve(*overrides, knots=KNOTS):
        key = (tuple(overrides), knots)
        if key not in cache:
            result = build_problem(compose(*overrides, f"maneuver.knots={knots}")).solve()
            assert result.converged, result.status
            cache[key] = result.trajectory
        return cache[key]

    return _solve


@pytest.fixture(scope="module")
def motions(solved, retargeter):
    return {name: (solved(*ov), retargeter.run(solved(*ov))) for name, ov in (("spin", SPIN), ("run", RUN))}


def plain(cassie_mjcf):
    m = mujoco.MjModel.from_xml_path(str(cassie_mjcf))
    return m, mujoco.MjData(m)


def resimulate(cassie_mjcf, qpos):
    """Per knot: CoM, foot points, pelvis quaternion, connect residual, joint margin (plain MuJoCo)."""
    m, d = plain(cassie_mjcf)
    pelvis = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "cassie-pelvis")
    root = m.body_rootid[pelvis]
    sites = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, s) for s in ("left-foot-pt", "right-foot-pt")]
    hinges = [j for j in range(m.njnt) if m.jnt_limited[j] and m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    out = {"com": [], "feet": [], "quat": [], "loop": [], "margin": []}
    for q in qpos:
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        out["com"].append(d.subtree_com[root].copy())
        out["feet"].append(d.site_xpos[sites].copy())
        out["quat"].append(d.xquat[pelvis].copy())
        rows = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        assert rows.sum() == 12  # four connects, three rows each
        out["loop"].append(np.abs(d.efc_pos[rows]).max())
        out["margin"].append(min(min(q[m.jnt_qposadr[j]] - m.jnt_range[j, 0], m.jnt_range[j, 1] - q[m.jnt_qposadr[j]])
                                 for j in hinges))
    return {k: np.array(v) for k, v in out.items()}


@pytest.mark.parametrize("name", ["spin", "run"])
def test_resimulated_motion_matches_the_srbm(motions, cassie_mjcf, model, name):
    tr, motion = motions[name]
    assert motion.qpos.shape == (tr.num_knots, model.nq) and motion.qvel.shape == (tr.num_knots, model.nv)
    sim = resimulate(cassie_mjcf, motion.qpos)
    assert np.linalg.norm(sim["com"] - tr.p, axis=1).max() < 0.005
    stance = tr.contact
    foot_err = np.linalg.norm(sim["feet"] - tr.foot_pos, axis=2)
    assert foot_err[stance].max() < 0.005
    assert sim["loop"].max() <= 1e-4          # closed chains to 0.1 mm
    assert sim["margin"].min() >= 0.0         # joints in range
    # the pelvis carries the SRBM orientation (the paper's mapping)
    angle = 2 * np.arccos(np.minimum(np.abs(np.sum(sim["quat"] * tr.q, axis=1)), 1.0))
    assert angle.max() < 2e-3
    # swing feet stay above the ground, and clear it in the middle of a swing
    assert sim["feet"][~stance][:, 2].min() > -0.005
    verdict = kinematics_verdict(motion, tr, model)
    assert verdict["feasible"], verdict["reason"]
    assert verdict["max_com_error_m"] == pytest.approx(np.linalg.norm(sim["com"] - tr.p, axis=1).max(), abs=1e-9)
    assert 0 < verdict["max_torque_ratio"] <= 1.0


def test_swing_feet_lift_off_clear_the_apex_and_touch_down(motions, cassie_mjcf, fullbody):
    tr, motion = motions["run"]
    feet = resimulate(cassie_mjcf, motion.qpos)["feet"]
    apex = fullbody.retarget.swing_apex_m
    for foot in range(2):
        swing = ~tr.contact[:, foot]
        z = feet[swing, foot, 2]
        assert z.max() == pytest.approx(apex, abs=0.01)            # the configured clearance
        assert z[0] < 0.01 and z[-1] < 0.01                         # on the ground at both ends
        if swing[-1]:  # a swing into the end of the cycle lands on the next loop's first stance point
            first = int(np.flatnonzero(tr.contact[:, foot])[0])
            shift = (tr.p[-1] - tr.p[0]) * np.array([1, 1, 0])
            np.testing.assert_allclose(feet[-1, foot], tr.foot_pos[first, foot] + shift, atol=0.01)


@pytest.mark.parametrize("name", ["spin", "run"])
def test_qvel_is_consistent_with_qpos(motions, cassie_mjcf, name):
    tr, motion = motions[name]
    m, d = plain(cassie_mjcf)
    # one knot's qvel integrated over half a step each way reproduces the neighbours' difference
    errs, steps = [], []
    for sl in tr.mode_slices():
        for k in range(sl.start + 1, sl.stop - 1):
            h = tr.t[k + 1] - tr.t[k - 1]
            fd = np.zeros(m.nv)
            mujoco.mj_differentiatePos(m, fd, h, motion.qpos[k - 1], motion.qpos[k + 1])
            errs.append(np.linalg.norm(fd - motion.qvel[k]))
            steps.append(np.linalg.norm(fd))
    assert np.median(np.array(errs) / np.array(steps)) < 0.05
    site_ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, s) for s in ("left-foot-pt", "right-foot-pt")]
    pelvis = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "cassie-pelvis")
    for k in range(tr.num_knots):
        d.qpos[:] = motion.qpos[k]
        d.qvel[:] = motion.qvel[k]
        mujoco.mj_forward(m, d)
        rows = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        j_eq = d.efc_J.reshape(d.nefc, m.nv)[rows]
        assert np.abs(j_eq @ motion.qvel[k]).max() < 1e-6       # the rods' velocity constraints hold
        jc = np.zeros((3, m.nv))
        mujoco.mj_jacSubtreeCom(m, d, jc, pelvis)
        np.testing.assert_allclose(jc @ motion.qvel[k], tr.v[k], atol=1e-6)   # the SRBM CoM velocity
        for f in np.flatnonzero(tr.contact[k]):
            js = np.zeros((3, m.nv))
            mujoco.mj_jacSite(m, d, js, None, site_ids[f])
            assert np.abs(js @ motion.qvel[k]).max() < 1e-6     # stance feet do not slide


def test_verdict_catches_a_com_out_of_reach(motions, retargeter, model):
    tr, _ = motions["run"]
    lifted = dataclasses.replace(tr, p=tr.p + np.array([0.0, 0.0, 0.3]))
    verdict = kinematics_verdict(retargeter.run(lifted), lifted, model)
    assert not verdict["feasible"]
    assert verdict["max_com_error_m"] > 0.005 or verdict["max_foot_error_m"] > 0.005
    assert verdict["reason"].startswith(f"knot {verdict['worst_knot']}:") and "\n" not in verdict["reason"]


def test_torque_ratio_scales_with_the_forces_and_is_caught(motions, model):
    tr, motion = motions["spin"]
    base = kinematics_verdict(motion, tr, model)
    strong = dataclasses.replace(tr, foot_force=10 * tr.foot_force)
    verdict = kinematics_verdict(motion, strong, model)
    # quasi-static torques are linear in the forces: ten times the GRFs, ten times the ratio
    assert verdict["max_torque_ratio"] == pytest.approx(10 * base["max_torque_ratio"], rel=1e-9)
    assert not verdict["feasible"] and "torque limit" in verdict["reason"]


def test_torques_match_a_virtual_work_check(motions, retargeter):
    """tau . dq = -F . dx_foot for any velocity that keeps the rods closed (virtual work)."""
    from srbm.fullbody.statics import Statics

    tr, motion = motions["run"]
    kin = retargeter.kin
    statics = Statics(kin)
    k = int(np.argmax(tr.foot_force[:, :, 2].sum(axis=1)))
    tau, residual = statics.torques(motion.qpos[k], tr.foot_force[k], tr.contact[k])
    assert residual < 1e-8
    kin.forward(motion.qpos[k])
    _, j_eq = kin.equality_rows()
    # velocities of the legs (root fixed) that keep the closed chains closed and the springs still
    fixed = np.zeros((6 + len(kin.spring_dofs), kin.model.nv))
    fixed[np.arange(6), np.arange(6)] = 1
    fixed[6 + np.arange(len(kin.spring_dofs)), kin.spring_dofs] = 1
    a = np.vstack([j_eq, fixed])
    null = np.linalg.svd(a)[2][np.linalg.matrix_rank(a):]
    rng = np.random.default_rng(0)
    for _ in range(5):
        dq = null.T @ rng.normal(size=null.shape[0])
        work_motors = tau @ dq[kin.motor_dofs]
        work_forces = sum(tr.foot_force[k, f] @ (kin.site_jacobian(kin.foot_sites[f]) @ dq)
                          for f in np.flatnonzero(tr.contact[k]))
        assert work_motors == pytest.approx(-work_forces, rel=1e-6, abs=1e-9)


def test_torques_where_lapacks_svd_fails_are_the_same_motor_torques(motions, retargeter, monkeypatch):
    """The fallback of srbm.fullbody.statics.least_squares (regularized normal equations, used
    where LAPACK's SVD does not converge) gives the motor torques of the SVD solution."""
    from srbm.fullbody import statics as statics_module

    tr, motion = motions["run"]
    statics = statics_module.Statics(retargeter.kin)
    k = int(np.argmax(tr.foot_force[:, :, 2].sum(axis=1)))
    tau, _ = statics.torques(motion.qpos[k], tr.foot_force[k], tr.contact[k])

    def no_convergence(*args, **kwargs):
        raise np.linalg.LinAlgError("SVD did not converge in Linear Least Squares")

    monkeypatch.setattr(statics_module.np.linalg, "lstsq", no_convergence)
    fallback, residual = statics.torques(motion.qpos[k], tr.foot_force[k], tr.contact[k])
    assert np.max(np.abs(fallback - tau)) <= 1e-6 * np.max(np.abs(tau)) and residual < 1e-6
    nan_forces = np.full_like(tr.foot_force[k], np.nan)
    assert np.all(np.isnan(statics.torques(motion.qpos[k], nan_forces, tr.contact[k])[0]))


def test_batched_motor_torques_are_the_per_knot_torques(motions, retargeter):
    """Statics.motor_torques (all knots in one regularized, refined solve: the feed-forward
    tables) gives every stance knot's motor torques of Statics.torques (one SVD per knot) to
    rounding, and a batch holding a non-finite knot falls back to knot-by-knot solves."""
    from srbm.fullbody.statics import Statics

    statics = Statics(retargeter.kin)
    for name in ("run", "spin"):
        tr, motion = motions[name]
        stance = np.flatnonzero(tr.contact.any(axis=1))
        batched = statics.motor_torques(motion.qpos[stance], tr.foot_force[stance], tr.contact[stance])
        single = np.stack([statics.torques(motion.qpos[k], tr.foot_force[k], tr.contact[k])[0] for k in stance])
        assert batched.shape == single.shape and np.max(np.abs(single)) > 10          # N m: real loads
        assert np.max(np.abs(batched - single)) < 1e-9, name
    forces = tr.foot_force[stance].copy()
    forces[1] = np.nan
    broken = statics.motor_torques(motion.qpos[stance], forces, tr.contact[stance])
    assert np.all(np.isnan(broken[1])) and np.max(np.abs(broken[[0, 2]] - single[[0, 2]])) < 1e-9
    assert statics.motor_torques(motion.qpos[:0], tr.foot_force[:0], tr.contact[:0]).shape == (0, single.shape[1])


def test_broken_loops_and_joint_ranges_are_caught(motions, model):
    tr, motion = motions["run"]
    from srbm.robot_model import default_robot_model

    STANDING_QPOS_35 = np.array(default_robot_model().standing_qpos)
    open_loops = dataclasses.replace(motion, qpos=np.tile(STANDING_QPOS_35, (tr.num_knots, 1)))
    verdict = kinematics_verdict(open_loops, tr, model, FeasibilityTolerances(com_m=10, foot_m=10))
    assert not verdict["feasible"] and "closed chains" in verdict["reason"]
    assert verdict["max_loop_error_m"] > 0.005   # the rounded simulator pose: plantar rods 6.6 mm off
    bent = motion.qpos.copy()
    knee = model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "left-knee")]
    bent[3, knee] = model.jnt_range[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "left-knee"), 1] + 0.05
    verdict = kinematics_verdict(dataclasses.replace(motion, qpos=bent), tr, model,
                                 FeasibilityTolerances(com_m=10, foot_m=10, loop_m=10))
    assert not verdict["feasible"] and verdict["worst_knot"] == 3
    assert verdict["min_joint_margin_rad"] == pytest.approx(-0.05, abs=1e-9)


def test_standing_pose_closes_the_loops(retargeter, cassie_mjcf):
    from srbm.robot_model import default_robot_model

    STANDING_QPOS_35 = np.array(default_robot_model().standing_qpos)
    rounded, solved = resimulate(cassie_mjcf, [STANDING_QPOS_35, retargeter.standing])["loop"]
    assert rounded > 0.005          # the simulator's printed qpos_init: plantar rods 5-7 mm open
    assert solved < 1e-5
    assert np.abs(retargeter.standing - STANDING_QPOS_35).max() < 0.05   # still that pose


def test_bad_input_is_a_one_line_error(motions, retargeter, model):
    tr, motion = motions["run"]
    with pytest.raises(ValueError, match="retarget the trajectory first"):
        kinematics_verdict(None, tr, model)
    with pytest.raises(ValueError, match="knots"):
        kinematics_verdict(dataclasses.replace(motion, qpos=motion.qpos[:-1]), tr, model)
    broken = dataclasses.replace(tr, p=np.where(np.arange(tr.num_knots)[:, None] == 3, np.nan, tr.p))
    with pytest.raises(ValueError, match="NaN"):
        retargeter.run(broken)
    # a motion gone bad (NaN pose) is judged infeasible, not waved through by max() over NaNs
    nan_pose = motion.qpos.copy()
    nan_pose[2, 9] = np.nan
    assert not kinematics_verdict(dataclasses.replace(motion, qpos=nan_pose), tr, model)["feasible"]


def test_five_metre_spin_jump_is_not_feasible(solved, retargeter, model):
    # with the paper's constraints only, the NLP "converges" (the issue); the workspace terms
    # (on by default) make it infeasible already in the TO (tests/test_workspace_terms.py)
    tr = solved("maneuver=spin_jump", "height=5.0", "constraints.leg_length.min=null",
                "~constraints.leg_workspace", "~constraints.hip_roll_torque", "~constraints.motor_torque",
                "~constraints.stance_yaw")
    verdict = kinematics_verdict(retargeter.run(tr), tr, model)
    assert not verdict["feasible"]
    assert verdict["reason"].startswith("knot ") and "\n" not in verdict["reason"]
    assert verdict["max_torque_ratio"] > 1.0 or verdict["max_com_error_m"] > 0.005


def test_storage_round_trip_and_old_files(motions, tmp_path):
    tr, motion = motions["run"]
    full = motion.attach(tr)
    path = full.save(tmp_path / "full.npz")
    back = Trajectory.load(path)
    np.testing.assert_array_equal(back.qpos, motion.qpos)
    np.testing.assert_array_equal(back.qvel, motion.qvel)
    np.testing.assert_array_equal(back.qpos_quat, [3, 10, 24])   # pelvis and the two achilles balls
    assert set(back.fullbody) == set(motion.residuals)
    for name, value in motion.residuals.items():
        np.testing.assert_array_equal(back.fullbody[name], value)
    # a file of the old format (no full-body arrays) still loads
    old = tr.save(tmp_path / "old.npz")
    with np.load(old, allow_pickle=False) as data:
        assert "qpos" not in data.files
    loaded = Trajectory.load(old)
    assert loaded.qpos is None and loaded.qvel is None and loaded.fullbody is None
    with pytest.raises(ValueError, match="qpos"):
        dataclasses.replace(tr, qpos=motion.qpos[:-1], qvel=motion.qvel[:-1])
    with pytest.raises(ValueError, match="both or neither"):
        dataclasses.replace(tr, qpos=motion.qpos)


def test_sample_interpolates_qpos_on_the_manifold(motions):
    tr, motion = motions["spin"]
    full = motion.attach(tr)
    for k in (0, 3, tr.num_knots - 1):
        np.testing.assert_allclose(full.sample(tr.t[k])["qpos"], motion.qpos[k], atol=1e-12)
    mid = 0.5 * (tr.t[4] + tr.t[5])
    sample = full.sample(mid)
    for i in full.qpos_quat:
        assert np.linalg.norm(sample["qpos"][i:i + 4]) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(sample["qvel"], 0.5 * (motion.qvel[4] + motion.qvel[5]), atol=1e-12)
    plain_coords = np.setdiff1d(np.arange(motion.qpos.shape[1]), np.concatenate([np.arange(i, i + 4) for i in full.qpos_quat]))
    np.testing.assert_allclose(sample["qpos"][plain_coords], 0.5 * (motion.qpos[4] + motion.qpos[5])[plain_coords], atol=1e-12)


def test_blend_and_loop_carry_qpos(motions, solved, retargeter):
    tr, motion = motions["run"]
    a = motion.attach(tr)
    other = solved("maneuver=run", "speed=2.2", REACH)
    b = retargeter.run(other).attach(other)
    assert blend(a, b, 0.0).qpos == pytest.approx(a.qpos)
    half = blend(a, b, 0.5)
    assert half.qpos.shape == a.qpos.shape and half.fullbody is None
    for i in a.qpos_quat:
        np.testing.assert_allclose(np.linalg.norm(half.qpos[:, i:i + 4], axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(half.qpos[:, 0], 0.5 * (a.qpos[:, 0] + b.qpos[:, 0]), atol=1e-12)
    np.testing.assert_allclose(half.qvel, 0.5 * (a.qvel + b.qvel), atol=1e-12)
    ref = LoopedReference(a)
    t = np.array([0.05, 0.17])
    now, later = ref.at(t), ref.at(t + 2 * ref.period)
    np.testing.assert_allclose(later["qpos"][:, 0:3] - now["qpos"][:, 0:3], np.tile(2 * ref.displacement, (2, 1)), atol=1e-9)
    np.testing.assert_allclose(later["qpos"][:, 3:], now["qpos"][:, 3:], atol=1e-9)
    np.testing.assert_allclose(later["qvel"], now["qvel"], atol=1e-9)
    np.testing.assert_allclose(now["qpos"], a.sample(t)["qpos"], atol=1e-12)
    # the cycle closes: the last knot is the next loop's first, shifted by one period
    np.testing.assert_allclose(a.qpos[-1, 0:3], a.qpos[0, 0:3] + ref.displacement, atol=0.01)


def test_leg_length_min_is_rechecked(motions):
    tr, _ = motions["run"]
    legs = min(np.linalg.norm(tr.p[k] - tr.foot_pos[k, f]) for k in range(tr.num_knots) for f in range(2) if tr.contact[k, f])
    meta = dict(tr.meta, constraints=dict(tr.meta["constraints"]))
    meta["constraints"]["leg_length"] = dict(meta["constraints"]["leg_length"], min=legs + 0.01)
    short = dataclasses.replace(tr, meta=meta)
    assert verify(short)["leg_length.min"] == pytest.approx((legs + 0.01) ** 2 - legs ** 2, rel=1e-9)
    assert "leg_length.min" in failures(short, tol=1e-6)
    meta["constraints"]["leg_length"]["min"] = legs - 0.01
    assert verify(dataclasses.replace(tr, meta=meta))["leg_length.min"] == 0.0


def test_leg_length_min_bounds_the_solution(solved):
    tr = solved("maneuver=turn", "speed=2.0", "constraints.leg_length.min=0.45", knots=8)
    legs = [np.linalg.norm(tr.p[k] - tr.foot_pos[k, f]) for k in range(tr.num_knots) for f in range(2) if tr.contact[k, f]]
    assert min(legs) >= 0.45 - 1e-6
    assert verify(tr)["leg_length.min"] < 1e-6
