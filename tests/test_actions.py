"""The action centre (``env.pd.centre``, :mod:`srbm.env.actions`): a zero action commands the
nominal standing pose (``standing``) or the reference's retargeted joint angles at the end of
the step (``reference``), re-read here from the actuators' controls and the stored trajectory."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from conftest import cassie_xml
from env_fixtures import compose as env_compose
from srbm import Library
from srbm.env import make_env
from srbm.looped_reference import LoopedReference, ReferenceBatch
from srbm.rl.evaluate import policy_env_config


@pytest.fixture(scope="module")
def library(reference_library):
    return Library.load(reference_library)


def _env(library, centre: str, num_envs: int = 3):
    cfg = env_compose("reference", "none", [f"env.pd.centre={centre}", "env.init.mode=reference"])
    return make_env(cfg.env, cfg.reward, cfg.randomization, library, mjcf=cassie_xml(), num_envs=num_envs, seed=5)


def _ctrl_targets(env) -> np.ndarray:
    """The joint set-points the actuators hold now (ctrl / gear), (N, 10)."""
    act = env.layout.motor_actuator
    return np.stack([d.ctrl[act] for d in env.sim.datas]) / env.layout.gear


def test_a_zero_action_follows_the_reference_joint_angles(library):
    env = _env(library, "reference")
    env.reset()
    t_end = env.episode_time + env.policy_dt
    td = env.reset()
    td["action"] = torch.zeros(env.num_envs, 10)
    env.step(td)
    got = _ctrl_targets(env)
    for i, ref in enumerate(env.references()):
        expected = ref.at(float(env._t0[i] + t_end[i]))["qpos"][env.layout.motor_qpos]
        np.testing.assert_allclose(got[i], expected, atol=1e-9)
    # the reference moves: the commanded pose is not the standing one
    assert np.abs(got - env.sim.nominal_motor).max() > 0.05


def test_an_action_offsets_its_centre_by_the_scale(library):
    for centre in ("standing", "reference"):
        env = _env(library, centre)
        td = env.reset()
        zero = td.clone()
        zero["action"] = torch.zeros(env.num_envs, 10)
        t_end = env.episode_time + env.policy_dt
        centres = env._action_centre(env, t_end).copy()
        action = torch.linspace(-0.9, 0.9, 10).repeat(env.num_envs, 1)
        td["action"] = action
        env.step(td)
        np.testing.assert_allclose(_ctrl_targets(env), centres + env.action_scale * action.double().numpy(), atol=1e-6)
        if centre == "standing":
            np.testing.assert_allclose(centres, np.broadcast_to(env.sim.nominal_motor, centres.shape))


def test_batched_joint_angles_match_each_reference(library):
    refs = [LoopedReference(library.entry(i)) for i in range(2)]
    batch = ReferenceBatch(refs)
    assert batch.has_qpos
    rng = np.random.default_rng(0)
    times = rng.uniform(0, 3 * max(r.period for r in refs), 40)
    which = rng.integers(0, 2, 40)
    joint = batch.at(times, which)["joint_qpos"]
    from srbm.env.robot import RobotLayout, build_model

    motor = RobotLayout.from_model(build_model(cassie_xml())).motor_qpos
    for k in range(40):
        np.testing.assert_allclose(joint[k, motor], refs[which[k]].at(times[k])["qpos"][motor], atol=1e-9)


def test_eval_takes_the_policys_action_interface_from_its_checkpoint():
    cfg = env_compose("reference", "none", ["env.pd.centre=standing"])
    state = {"config": {"env": {"pd": {"centre": "reference", "action_scale": [0.1] * 5}}}}
    env = policy_env_config(cfg.env, state)
    assert env.pd.centre == "reference" and list(env.pd.action_scale) == [0.1] * 5
    assert list(env.pd.kp) == list(cfg.env.pd.kp)          # the rest stays the command's
    assert policy_env_config(cfg.env, {}).pd.centre == "standing"


def test_an_unknown_centre_is_named(library):
    with pytest.raises(Exception, match="action centre"):
        _env(library, "crouching")


def test_a_misspelt_centre_is_a_one_line_config_error(reference_library, tmp_path):
    from conftest import run_cli

    proc = run_cli("task=train", "env.pd.centre=refrence", f"reference.dir={reference_library}",
                   f"hydra.run.dir={tmp_path / 'run'}")
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and "env.pd.centre='refrence'" in lines[0] and "reference" in lines[0]


def test_a_reference_centre_needs_full_body_states(tmp_path):
    """A library solved without retargeting cannot centre actions on joint angles: one line, exit 2."""
    from conftest import run_cli

    lib = tmp_path / "lib"
    proc = run_cli("library=run_speeds", "library.values=[1.0,1.2]", "fullbody.enabled=false",
                   "output.recording=false", "output.plots=false", f"library.dir={lib}",
                   f"hydra.run.dir={tmp_path / 'job'}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    proc = run_cli("task=train", "env.init.mode=standing", "env.pd.centre=reference", f"reference.dir={lib}",
                   f"hydra.run.dir={tmp_path / 'run'}")
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and "env.pd.centre=reference" in lines[0] and "full-body" in lines[0]


def _static_torques(env, ref, t: float) -> np.ndarray:
    """The motor torques (the robot's motor order) that hold ``ref``'s GRFs at time ``t``, solved
    here from the statics directly (not from the environment's phase table)."""
    from srbm.fullbody.model import Kinematics
    from srbm.fullbody.statics import Statics

    statics = Statics(Kinematics(env.sim.base))
    r = ref.at(t)
    tau, residual = statics.torques(r["qpos"], r["foot_force"], np.asarray(r["contact"], bool))
    assert residual < 1e-6
    order = [statics.kin.motor_names.index(n) for n in env.robot.motors]
    return tau[order]


def test_the_feedforward_centre_adds_the_static_support_torques_over_kp(library):
    """At a grid phase the set-point is the reference joint angles plus tau_static / kp exactly;
    between grid phases within 2 % of the stance knee's offset; in a stance the knee's offset is
    large (the support torque a plain reference centre leaves to the servo's sag)."""
    from srbm.env.actions import FEEDFORWARD_GRID

    env = _env(library, "reference_feedforward", num_envs=1)
    env.reset()
    ref = env.references()[0]
    knee = env.robot.motors.index("left-knee")                  # left knee
    worst = 0.0
    for g in (3, 10, 40, 41):                                    # grid phases, both feet's stances
        t = g * ref.period / FEEDFORWARD_GRID
        env._t0[:] = 0.0
        centre = env._action_centre(env, np.array([t]))[0]
        joints = ref.at(t)["qpos"][env.layout.motor_qpos]
        expected = joints + _static_torques(env, ref, t) / env.pd_kp
        np.testing.assert_allclose(centre, expected, atol=1e-9)
        worst = max(worst, abs(centre[knee] - joints[knee]), abs(centre[knee + 5] - joints[knee + 5]))
    assert worst > 0.3            # rad: tens of N m at kp 96
    t = 10.5 * ref.period / FEEDFORWARD_GRID
    centre = env._action_centre(env, np.array([t]))[0]
    exact = ref.at(t)["qpos"][env.layout.motor_qpos] + _static_torques(env, ref, t) / env.pd_kp
    assert abs(centre[knee] - exact[knee]) < 0.02 * max(abs(exact[knee] - ref.at(t)["qpos"][env.layout.motor_qpos][knee]), 0.1)


def test_the_feedforward_centre_holds_the_robot_up(library):
    """Zero actions from reference starts: with the plain reference centre the stance leg sags
    (its pelvis drops); with the feed-forward it carries the body, the pelvis stays higher."""
    heights = {}
    for centre in ("reference", "reference_feedforward"):
        env = _env(library, centre, num_envs=4)
        td = env.reset()
        for _ in range(8):
            td["action"] = torch.zeros(env.num_envs, 10)
            td = env.step(td)["next"]
        heights[centre] = env.last_state.pelvis_pos[:, 2].mean()
        env.close()
    assert heights["reference_feedforward"] > heights["reference"] + 0.03, heights


def test_the_zero_action_bench_reports_each_centre(reference_library, tmp_path):
    """``python -m srbm.bench.zero_action``: one row per centre and speed, the same starts, and the
    feed-forward's pelvis higher after 0.2 s than the plain reference centre's."""
    import json

    from srbm.bench.zero_action import main

    out = tmp_path / "zero.json"
    main(["--speeds", "1.0", "--robots", "3", "--json", str(out), f"reference.dir={reference_library}",
          "randomization=none"])
    rows = {r["centre"]: r for r in json.loads(out.read_text())["results"]}
    assert set(rows) == {"reference", "reference_feedforward"}
    for row in rows.values():
        assert 1 <= row["mean_episode_length"] <= 250 and abs(sum(row["terminations"].values()) - 1) < 1e-9
    assert rows["reference_feedforward"]["pelvis_height_after_8_steps"] > rows["reference"]["pelvis_height_after_8_steps"]
