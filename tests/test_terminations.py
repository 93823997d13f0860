"""Termination terms (srbm.env.terminations): each term against a state built by hand or in
MuJoCo, the manager's first-term-fires rule, the anchors' defaults and the wiring into the env."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from env_fixtures import REPO, SyntheticProvider, cassie_mjcf, compose
from srbm.robot_model import standing_qpos
from srbm import rotations as quat
from srbm.env import make_env
from srbm.env.locomotion_env import TERMINATION_REASONS
from srbm.env.sim import StepState
from srbm.env.terminations import TERMINATION_TERMS, TerminationManager, default_config

torch.set_num_threads(1)
MJCF = cassie_mjcf()


@pytest.fixture(scope="module")
def provider():
    return SyntheticProvider()


@pytest.fixture(scope="module")
def cfg():
    return compose("reference", "none")


def _state(n: int) -> StepState:
    """n robots standing upright at 1 m on the reference CoM, nothing touching, reward 1."""
    s = StepState(*[None] * 17)
    s.qpos = np.zeros((n, 35))
    s.pelvis_pos = np.tile([0.0, 0.0, 1.0], (n, 1))
    s.pelvis_rot = np.tile(np.eye(3), (n, 1, 1))
    s.com = np.tile([0.0, 0.0, 0.9], (n, 1))
    s.ref = {"p": np.tile([0.0, 0.0, 0.9], (n, 1))}
    s.floor_contact = np.zeros((n, 4), bool)
    s.body_id = {"world": 0, "pelvis": 1, "left-foot": 2, "left-knee": 3}
    s.diverged = np.zeros(n, bool)
    s.reward = np.ones(n)
    s.steps = np.full(n, 10)
    return s


def term(name):
    return TERMINATION_TERMS.get(name)


def test_pelvis_height_and_tilt_against_hand_made_states():
    s = _state(4)
    s.pelvis_pos[:, 2] = [1.0, 0.61, 0.59, 0.2]
    assert term("pelvis_height")(s, min_height=0.6).tolist() == [False, False, True, True]
    # tilt: the angle of the pelvis z axis from vertical, whatever the axis of the rotation
    s.pelvis_rot = quat.to_matrix(quat.from_rotvec(np.array([[0.79, 0, 0], [0, -0.81, 0], [0.5, 0.5, 0.3],
                                                              [0.0, 0.0, 3.0]])))
    assert term("tilt")(s, max_angle=0.8).tolist() == [False, True, False, False]   # |(0.5,0.5)| = 0.707
    s.pelvis_rot[2] = quat.to_matrix(quat.from_rotvec(np.array([0.6, 0.6, 0.0])))  # 0.849 rad
    assert term("tilt")(s, max_angle=0.8)[2]


def test_fall_contact_reads_the_named_bodies_only():
    s = _state(3)
    s.floor_contact[0, 2] = True          # a foot on the floor: not a fall
    s.floor_contact[1, 3] = True          # a knee on the floor
    s.floor_contact[2, [1, 2]] = True     # pelvis and foot
    assert term("fall_contact")(s, bodies=["pelvis", "left-knee"]).tolist() == [False, True, True]
    assert term("fall_contact")(s, bodies=[]).tolist() == [False] * 3
    with pytest.raises(KeyError, match="no body 'left-shinn'"):
        term("fall_contact")(s, bodies=["left-shinn"])


def test_reward_threshold_diverged_and_com_distance():
    s = _state(4)
    s.reward = np.array([0.39, 0.4, 0.9, 0.0])
    s.steps = np.array([10, 10, 10, 2])
    assert term("reward_below")(s, threshold=0.4).tolist() == [True, False, False, True]
    assert term("reward_below")(s, threshold=0.4, grace_steps=3).tolist() == [True, False, False, False]
    s.diverged = np.array([False, True, False, False])
    assert term("diverged")(s).tolist() == [False, True, False, False]
    s.com[:, :] = s.ref["p"] + np.array([[0.3, 0.4, 0.0], [0.0, 0.0, 0.49], [0.0, 0.0, 0.51], [1.0, 0.0, 0.0]])
    assert term("com_distance")(s, max_distance=0.5).tolist() == [False, False, True, True]   # |(0.3,0.4)| = 0.5
    assert term("com_distance")(s, max_distance=0.5, axes=["y", "z"]).tolist() == [False, False, True, False]


def test_the_first_declared_term_that_fires_names_the_end():
    manager = TerminationManager({"terms": {
        "diverged": {"func": "diverged"}, "low": {"func": "pelvis_height", "params": {"min_height": 0.6}},
        "off": {"func": "tilt", "weight": 0.0}, "bad": {"func": "reward_below", "params": {"threshold": 0.5}}}})
    assert manager.reasons == ("none", "diverged", "low", "bad")      # weight 0 switches a term off
    s = _state(4)
    s.pelvis_pos[[1, 3], 2] = 0.3
    s.reward[[2, 3]] = 0.1
    s.diverged[3] = True
    codes, flags = manager.compute(s)
    assert [manager.reasons[c] for c in codes] == ["none", "low", "bad", "diverged"]
    assert flags["low"].tolist() == [False, True, False, True] and flags["bad"].tolist() == [False, False, True, True]


def test_bad_declarations_fail_in_one_line():
    with pytest.raises(ValueError, match="needs a term of func 'diverged'"):
        TerminationManager({"terms": {"low": {"func": "pelvis_height"}}})
    with pytest.raises(KeyError, match="unknown termination term 'pelvis_heigth'"):
        TerminationManager({"terms": {"d": {"func": "diverged"}, "x": {"func": "pelvis_heigth"}}})
    with pytest.raises(TypeError, match="min_hieght"):
        TerminationManager({"terms": {"d": {"func": "diverged"},
                                      "x": {"func": "pelvis_height", "params": {"min_hieght": 1}}}})


def test_defaults_are_the_anchors_and_compose():
    from hydra.errors import ConfigCompositionException

    rr = default_config("roadrunner")["terms"]
    assert rr["pelvis_low"]["params"]["min_height"] == 0.6 and rr["low_reward"]["params"]["threshold"] == 0.4
    apex = default_config("apex")["terms"]
    assert apex["pelvis_low"]["params"]["min_height"] == 0.4 and apex["low_reward"]["params"]["threshold"] == 0.3
    assert TerminationManager(default_config()).reasons == TERMINATION_REASONS
    defaults = OmegaConf.load(REPO / "conf/config.yaml").defaults
    assert {"termination": "roadrunner"} in [OmegaConf.to_container(d) for d in defaults if not isinstance(d, str)]
    c = compose("reference", "none", ["+termination=apex"])
    assert c.termination.terms.low_reward.params.threshold == 0.3
    with pytest.raises(ConfigCompositionException):
        compose("reference", "none", ["+termination=apex", "termination.terms.tilted.parms={}"])


def test_env_ends_episodes_by_the_declared_terms(cfg, provider):
    """A lying robot has fallen (MuJoCo's own contacts); an impossible reward threshold ends every
    episode at its first step with that reason; a bad body name fails when the env is built."""
    env = make_env(cfg.env, cfg.reward, cfg.randomization, provider, mjcf=MJCF, num_envs=2)
    env.reset()
    model = env.sim.base
    lying = standing_qpos(model)
    lying[3:7] = quat.from_rotvec(np.array([0.0, np.pi / 2, 0.0]))      # pitched onto its back
    lying[2] = 0.12
    env.sim.reset(0, lying, np.zeros(model.nv), env.sim.nominal_motor)
    env.sim.reset(1, env.sim.place(1, standing_qpos(model), np.zeros(2), 0.0), np.zeros(model.nv),
                  env.sim.nominal_motor)
    state = env._state(env._prev_action, env._prev_action)
    assert state.floor_contact[1, env.sim.body_id["left-foot"]] and not state.floor_contact[1, 1]
    codes = env._termination(state, np.zeros(2, bool), np.ones(2))
    assert [env.termination_reasons[c] for c in codes] == ["fallen", "none"]

    strict = OmegaConf.to_container(compose("reference", "none", ["+termination=roadrunner"]).termination, resolve=True)
    strict["terms"]["low_reward"]["params"]["threshold"] = 1.01
    env = make_env(cfg.env, cfg.reward, cfg.randomization, provider, mjcf=MJCF, num_envs=3, termination_cfg=strict)
    td = env.reset()
    td["action"] = torch.zeros(3, 10)
    out = env.step(td)["next"]
    assert out["terminated"].all()
    assert {env.termination_reasons[int(c)] for c in out["termination_reason"].reshape(-1)} == {"low_reward"}
    bad = {"terms": {"d": {"func": "diverged"}, "f": {"func": "fall_contact", "params": {"bodies": ["pelvis"]}}}}
    with pytest.raises(KeyError, match="no body 'pelvis'"):
        make_env(cfg.env, cfg.reward, cfg.randomization, provider, mjcf=MJCF, num_envs=1, termination_cfg=bad)
