"""Which robot an env, a term and a policy are of (issue 27): term params that name robot parts
(``robot.fall_bodies``) are looked up in the env's own description, an env config written by
hand gets the robot its ``env.name`` names, and a policy runs only on the robot, the observation
and the actions it was trained with."""

from __future__ import annotations

import pytest

from srbm.env.rewards import RewardManager
from srbm.env.terminations import TerminationManager, default_config
from srbm.errors import ConfigError
from srbm.robot_model import default_robot_model, env_robot_model, robot_model_of


def test_term_params_name_the_robot_s_parts():
    cassie, h1 = default_robot_model("cassie"), default_robot_model("h1")
    cfg = default_config()                      # detached from any composed robot
    assert cfg["terms"]["fallen"]["params"]["bodies"] == "robot.fall_bodies"
    for robot in (cassie, h1):
        fallen = next(t for t in TerminationManager(cfg, robot).terms if t.name == "fallen")
        assert fallen.params["bodies"] == robot.fall_bodies
    assert cassie.fall_bodies != h1.fall_bodies
    reward = {"terms": {"hip_yaw": {"func": "joint_velocity", "weight": 1.0,
                                    "params": {"joints": "robot.joint_groups.hip_yaw"}}}}
    assert RewardManager(reward, h1).terms[0].params["joints"] == ["left_hip_yaw_joint", "right_hip_yaw_joint"]
    assert RewardManager(reward).terms[0].params["joints"] == cassie.joint_groups["hip_yaw"]   # None: the default
    typo = {"terms": {"hip_yaw": {**reward["terms"]["hip_yaw"], "params": {"joints": "robot.joint_groups.hip_yow"}}}}
    with pytest.raises(ConfigError, match=r"reward term 'hip_yaw' params.joints: robot.joint_groups.hip_yow: "
                                          r"the h1 description has no such part \(robot.model.joint_groups: hip_roll, hip_yaw\)"):
        RewardManager(typo, h1)


def test_an_env_config_without_a_robot_gets_the_one_its_name_names():
    assert env_robot_model(None, "h1").name == "h1"
    assert env_robot_model(None, None).name == "cassie"
    assert env_robot_model(None, "cassie_rough").name == "cassie"        # a name that is no robot's
    h1 = default_robot_model("h1").to_plain()
    assert env_robot_model(h1, "h1").name == "h1" and env_robot_model(h1, None).name == "h1"
    with pytest.raises(ConfigError, match="env.name=cassie is the cassie's env, but env.robot describes the h1"):
        env_robot_model(h1, "cassie")


def test_a_robot_without_a_description_cannot_be_retargeted():
    with pytest.raises(ConfigError, match="robot.model is null.*fullbody.enabled=false"):
        robot_model_of({"mass": 30.0, "model": None})
    assert robot_model_of({"model": default_robot_model("h1").to_plain()}).name == "h1"


def test_a_policy_keeps_its_robot_observation_and_actions():
    from srbm.rl.evaluate import policy_env_config

    h1 = default_robot_model("h1").to_plain()
    terms = {"clock": {"func": "clock", "params": {}}}
    state = {"config": {"env": {"name": "h1", "robot": h1, "pd": {"kp": [1.0] * 5},
                                "observation": {"terms": terms}}}}
    env = policy_env_config({"name": "h1", "robot": h1, "pd": {"kp": [9.0] * 5, "centre": "standing"},
                             "observation": {"terms": {"other": {}}, "foot_point": [0, 0, -0.07]}}, state)
    assert env["pd"] == {"kp": [1.0] * 5, "centre": "standing"}
    assert env["observation"] == {"terms": terms, "foot_point": [0, 0, -0.07]}
    with pytest.raises(ConfigError, match="trained on the h1, this env is the cassie's: evaluate it with robot=h1"):
        policy_env_config({"name": "cassie", "robot": None}, state)
    old = {"config": {"env": {"pd": {"kp": [1.0] * 5}}}}       # a checkpoint from before robots were declared
    with pytest.raises(ConfigError, match="trained on the cassie, this env is the h1's"):
        policy_env_config({"name": "h1", "robot": h1}, old)


def test_a_training_s_evaluation_speeds_are_checked_before_it_runs():
    from srbm.checks import check_eval_speeds

    check_eval_speeds({"every": 10, "speeds": [1.0, 2.0, 2.6]}, (0.1, 2.6), "run_speeds")
    check_eval_speeds({"every": -1, "speeds": [3.0]}, (0.1, 2.6), "run_speeds")   # no evaluation: no check
    with pytest.raises(ConfigError, match=r"train.eval.speeds has 3 m/s, outside the run_speeds library's range "
                                          r"\[0.1, 2.6\] m/s"):
        check_eval_speeds({"every": 10, "speeds": [1.0, 3.0]}, (0.1, 2.6), "run_speeds")


def test_a_checkpoint_saved_with_part_lists_resumes_under_named_parts():
    """Checkpoints from before the terms named robot parts hold the lists themselves: resuming one
    under today's YAMLs (``robot.fall_bodies``) finds nothing changed; another robot's lists do."""
    from srbm.rl.resume import resume_mismatches

    cassie = default_robot_model("cassie")
    named = {"env": {"robot": cassie.to_plain()},
             "termination": {"terms": {"fallen": {"func": "fall_contact", "params": {"bodies": "robot.fall_bodies"}}}},
             "reward": {"terms": {"hip_roll": {"func": "joint_velocity",
                                               "params": {"joints": "robot.joint_groups.hip_roll", "scale": 1.0}}}}}
    saved = {"env": {},
             "termination": {"terms": {"fallen": {"func": "fall_contact", "params": {"bodies": cassie.fall_bodies}}}},
             "reward": {"terms": {"hip_roll": {"func": "joint_velocity",
                                               "params": {"joints": cassie.joint_groups["hip_roll"], "scale": 1.0}}}}}
    keys = ("reward", "termination")
    assert resume_mismatches(saved, named, keys) == []
    other = {**saved, "termination": {"terms": {"fallen": {"func": "fall_contact", "params": {"bodies": ["x"]}}}}}
    assert resume_mismatches(other, named, keys) == ["termination.terms"]


@pytest.mark.parametrize("robot", ["cassie", "h1"])
def test_a_checkpoint_from_before_the_pd_loop_moved_resumes(robot):
    """A run saved between the robot descriptions (cdffd88) and the PD loop's move into them
    holds ``env.robot`` without ``pd`` (nor ``init_noise_joints``), its terms' part lists and its
    env's own foot point and noisy joints: over every setting a resume compares, it matches
    today's composed config (which takes those from the description); a changed gain or foot
    point does not."""
    import copy

    from srbm.config import compose
    from srbm.rl.resume import RESUME_MUST_MATCH, resume_mismatches
    from srbm.tasks.rl_config import rl_run

    current = rl_run(compose([f"robot={robot}", "task=train"])).config
    description = default_robot_model(robot)
    saved = copy.deepcopy(current)
    saved["env"]["robot"].pop("pd")
    saved["env"]["robot"].pop("init_noise_joints")
    assert current["env"]["observation"]["foot_point"] is None
    saved["env"]["observation"]["foot_point"] = {"cassie": [0.01965, 0.05375, 0.0], "h1": [0.0, 0.0, -0.070]}[robot]
    assert current["env"]["init"]["noisy_joints"] == description.init_noise_joints and len(description.init_noise_joints) == 6
    saved["termination"]["terms"]["fallen"]["params"]["bodies"] = description.fall_bodies
    for group in ("hip_roll", "hip_yaw"):
        saved["reward"]["terms"][group]["params"]["joints"] = description.joint_groups[group]
    assert current["termination"]["terms"]["fallen"]["params"]["bodies"] == "robot.fall_bodies"
    assert resume_mismatches(saved, current, RESUME_MUST_MATCH) == []
    saved["env"]["pd"]["kp"] = [1.0] * 5
    assert resume_mismatches(saved, current, RESUME_MUST_MATCH) == ["env.pd"]
    saved["env"]["pd"] = copy.deepcopy(current["env"]["pd"])
    saved["env"]["observation"]["foot_point"] = [0.0, 0.0, 0.0]
    assert resume_mismatches(saved, current, RESUME_MUST_MATCH) == ["env.observation"]


def test_a_mapping_setting_is_compared_whole_on_resume():
    """A run saved with an empty ``env.turns.libraries`` (the turn ablation needs none) resumes on
    the same config: the saved mapping is not filled with the default's entries; another mapping, or
    a saved config from before ``env.turns`` existed, compare as the values they are."""
    import copy

    from srbm.config import compose
    from srbm.rl.resume import RESUME_MUST_MATCH, resume_mismatches
    from srbm.tasks.rl_config import rl_run

    current = rl_run(compose(["task=train", "env.turns.reference=heading"])).config
    current["env"]["turns"]["libraries"] = {}                  # as a config built in code can hold it
    saved = copy.deepcopy(current)
    assert resume_mismatches(saved, current, RESUME_MUST_MATCH) == []
    saved["env"]["turns"]["libraries"] = {"90": "elsewhere"}
    assert resume_mismatches(saved, current, RESUME_MUST_MATCH) == ["env.turns"]
    plain = rl_run(compose(["task=train"])).config
    older = copy.deepcopy(plain)
    del older["env"]["turns"]                                  # a checkpoint from before turns
    assert resume_mismatches(older, plain, RESUME_MUST_MATCH) == []
