"""A second biped through the TO and the retargeting (issue 27): the Unitree H1, described by
conf/robot/h1.yaml alone (../shared/models/h1/h1.xml; no closed chains, torque motors, foot
sites added at load time). Its running step and a -90 deg spin jump converge, are re-checked
against their constraints and are feasible for the full body."""

from __future__ import annotations

import numpy as np
import pytest

from srbm.fullbody import Retargeter, kinematics_verdict
from srbm.fullbody.model import Kinematics
from srbm.robot_model import default_robot_model, load_model


@pytest.fixture(scope="module")
def h1():
    robot = default_robot_model("h1")
    return robot, load_model(None, robot)


def test_the_description_finds_the_parts(h1):
    robot, model = h1
    kin = Kinematics(model, robot)
    assert kin.motor_names == robot.motors and len(kin.motor_dofs) == 10
    assert model.neq == 0 and kin.spring_dofs.size == 0
    # the added foot sites sit 0.07 m below each ankle's pitch axis
    d = kin.forward(model.key_qpos[0])
    for site, body in zip(kin.foot_sites, kin.foot_bodies):
        offset = d.xmat[body].reshape(3, 3).T @ (d.site_xpos[site] - d.xpos[body])
        np.testing.assert_allclose(offset, [0.0, 0.0, -0.070], atol=1e-12)
    # the leg motors' limits are the file's: hips 200, knee 300, ankle 40 N m
    np.testing.assert_allclose(kin.torque_limit[:5], [200, 200, 200, 300, 40])


@pytest.mark.parametrize("overrides", [("maneuver=run", "speed=1.0"),
                                       ("maneuver=spin_jump", "height=1.2", "yaw=-90")],
                         ids=["run", "spin_jump"])
def test_h1_maneuvers_converge_and_are_feasible(compose, h1, overrides):
    from srbm.tasks.maneuver_config import build_problem
    from srbm.to.verify import assert_feasible

    robot, model = h1
    cfg = compose("robot=h1", *overrides)
    # the default constraint set, the beyond-the-paper terms with the H1's own numbers (tests/test_h1_limits.py)
    assert {"leg_workspace", "hip_roll_torque", "motor_torque"} <= set(cfg.constraints)
    problem = build_problem(cfg)
    result = problem.solve()
    assert result.converged, result.status
    tr = result.trajectory
    assert_feasible(tr)            # the independent NumPy re-check of every constraint it was given
    assert tr.mass == pytest.approx(51.65)   # the H1's body, not Cassie's
    motion = Retargeter(model, robot=robot).run(tr)
    verdict = kinematics_verdict(motion, tr, model, robot=robot)
    assert verdict["feasible"], verdict["reason"]
    assert verdict["max_com_error_m"] < 1e-3 and verdict["max_torque_ratio"] < 1.0


def test_the_held_joints_hold_the_standing_pose(h1):
    """The H1's torso and arms are no motors of the policy: their actuators become servos of
    the description's gains to the `home` angles. Started 0.3 rad off `home`, in the air with
    the legs' set-points at `home`, 0.5 s later they are back within 0.05 rad; with the hold's
    gains zeroed they stay off."""
    import copy

    from srbm.env.robot import RobotLayout, build_model
    from srbm.env.sim import BatchedRobot

    robot, _ = h1
    model = build_model(None, robot)

    def offset_after(held_kp: float) -> float:
        r = copy.deepcopy(robot)
        r.held_kp = held_kp
        layout = RobotLayout.from_model(model, r)
        assert layout.held_actuator.size == 9 and layout.motor_actuator.size == 10
        sim = BatchedRobot(model, layout, 1, kp=np.full(10, 300.0), kd=np.full(10, 6.0), substeps=25,
                           foot_point=[0.0, 0.0, -0.07])
        home = sim.nominal_qpos.copy()
        q0 = home.copy()
        q0[2] += 1.0                                   # in the air: only the servos act on the joints
        q0[layout.held_qpos] += 0.3
        sim.reset(0, q0, np.zeros(model.nv), home[layout.motor_qpos])
        for _ in range(20):                            # 0.5 s at 40 Hz
            sim.step(home[layout.motor_qpos][None])
        return float(np.abs(sim.datas[0].qpos[layout.held_qpos] - home[layout.held_qpos]).max())

    assert offset_after(robot.held_kp) < 0.05
    assert offset_after(0.0) > 0.2


def test_the_h1_environment_passes_torchrl_checks(tmp_path):
    """robot=h1 selects the H1's env (its PD loop, conf/env/locomotion.yaml), reward and termination
    terms on its own joints and bodies, references from its own library (run_speeds-h1): the
    env passes check_env_specs, observes 36 numbers (no passive joints) and acts on 10 motors."""
    from torchrl.envs.utils import check_env_specs

    from conftest import run_cli
    from srbm.config import compose
    from srbm.env import make_env
    from srbm.tasks.reference import load_provider
    from srbm.tasks.rl_config import rl_run

    lib = tmp_path / "lib"
    proc = run_cli("robot=h1", "library=run_speeds", "library.values=[0.5,1.0]", f"library.dir={lib}",
                   "output.recording=false", "output.plots=false", f"hydra.run.dir={tmp_path / 'job'}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "2 feasible for h1" in proc.stdout + proc.stderr
    # an entry knows its robot: a replay draws the H1, not the default robot
    from srbm.library import Library
    from srbm.viz.rerun_trajectory import _scene_for

    entry = Library.load(lib).entries()[0]
    assert entry.meta["robot"] == "h1" and _scene_for(None, entry).nq == entry.qpos.shape[1]
    cfg = compose(["robot=h1", "task=train", f"reference.dir={lib}", "randomization=paper"])
    assert cfg.env.name == "h1" and cfg.reward.terms.hip_roll.params.joints == "robot.joint_groups.hip_roll"
    run = rl_run(cfg)
    env = make_env(run.env, run.reward, run.randomization, load_provider(cfg), mjcf=run.mjcf, num_envs=2, seed=0,
                   termination_cfg=run.termination)
    # the terms' robot parts are the H1's, looked up in its description when the env is built
    base = env
    hip_roll = next(t for t in base.rewards.terms if t.name == "hip_roll")
    fallen = next(t for t in base.terminations.terms if t.name == "fallen")
    assert hip_roll.params["joints"] == ["left_hip_roll_joint", "right_hip_roll_joint"]
    assert "torso_link" in fallen.params["bodies"] and "left_ankle_link" not in fallen.params["bodies"]
    check_env_specs(env, seed=0)
    assert env.observation_spec["observation"].shape == (2, 36) and env.action_spec.shape == (2, 10)
    assert env.obs_slices["passive_joint_position"] == slice(33, 33)
    # the robot's YAML alone: the foot point is its foot sites' offset, the start noise on its hips
    assert cfg.env.observation.foot_point is None and cfg.env.init.noisy_joints == list(base.robot.init_noise_joints)
    assert np.allclose(base.sim.foot_point, [0.0, 0.0, -0.070])
    hips = [base.layout.joint_qpos[j] for j in ("left_hip_yaw_joint", "left_hip_roll_joint", "left_hip_pitch_joint",
                                                 "right_hip_yaw_joint", "right_hip_roll_joint", "right_hip_pitch_joint")]
    assert sorted(base._noisy_qpos.tolist()) == sorted(hips)


def test_a_robot_without_limits_runs_the_papers_terms(compose):
    """A new robot's YAML need not measure the beyond-the-paper numbers first: without
    ``limits:`` (here the H1's dropped) the terms that read them are off, named in the solution,
    and the spin jump (whose constraint set adds stance_yaw) still composes and converges."""
    from omegaconf import OmegaConf

    from srbm.tasks.maneuver_config import build_problem
    from srbm.to.constraints import off_terms
    from srbm.to.verify import assert_feasible

    def plain(c):
        return OmegaConf.to_container(c.constraints, resolve=True)

    with_limits = compose("robot=h1", "maneuver=spin_jump", "height=1.2")
    assert off_terms(plain(with_limits)) == []
    cfg = compose("robot=h1", "robot.limits=null", "maneuver=spin_jump", "height=1.2")
    off = {"leg_workspace", "hip_roll_torque", "motor_torque", "stance_yaw"}
    assert set(off_terms(plain(cfg))) == off and cfg.constraints.leg_length.min is None
    problem = build_problem(cfg)
    assert off.isdisjoint(t.term_name for t in problem.terms) and "leg_cone" in {t.term_name for t in problem.terms}
    result = problem.solve()
    assert result.converged, result.status
    assert_feasible(result.trajectory)
    assert set(result.trajectory.meta["constraints_off"]) == off
