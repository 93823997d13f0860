"""The observation as declared terms (srbm/env/observations.py): the paper's layout keeps the
published policies' order and sizes; widths come from the robot; bad declarations are one-line
errors; noise and clip act on their blocks only."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from conftest import REPO
from env_fixtures import SyntheticProvider, cassie_mjcf, compose
from srbm.env import make_env
from srbm.env.observations import ObservationManager, declared_terms
from srbm.robot_model import RobotModel, default_robot_model

# the layout the published policies were trained on (policies/run_reference.onnx's metadata,
# written before the observation was declared)
PUBLISHED = [["pelvis_orientation", 4], ["pelvis_angular_velocity", 3], ["left_foot_position", 3],
             ["right_foot_position", 3], ["motor_position", 10], ["motor_velocity", 10],
             ["passive_joint_position", 4], ["passive_joint_velocity", 4], ["commanded_speed", 1], ["clock", 2]]


def test_the_paper_layout_is_the_published_one():
    layout = ObservationManager(declared_terms("paper"), default_robot_model()).layout
    assert [list(item) for item in layout] == PUBLISHED
    import onnx   # a test dependency (pyproject [test])

    meta = {p.key: p.value for p in onnx.load(str(REPO / "policies/run_reference.onnx")).metadata_props}
    assert json.loads(meta["srbm_observation_layout"]) == PUBLISHED


def test_widths_come_from_the_robot():
    robot = RobotModel(name="four", motors=["a", "b", "c", "d"], passive_joints=[],
                       foot_bodies=["l", "r"], foot_sites=["ls", "rs"])
    manager = ObservationManager(declared_terms("paper"), robot)
    widths = dict(manager.layout)
    assert widths["motor_position"] == widths["motor_velocity"] == 4
    assert widths["passive_joint_position"] == 0 and manager.size == 4 + 3 + 6 + 8 + 0 + 3
    assert manager.slices["clock"] == slice(manager.size - 2, manager.size)


def test_bad_declarations_are_one_line_errors():
    robot = default_robot_model()
    terms = declared_terms("paper")
    with pytest.raises(KeyError, match="unknown observation term 'clok'"):
        ObservationManager({**terms, "clock": {"func": "clok"}}, robot)
    with pytest.raises(TypeError, match="left_foot_position"):
        ObservationManager({**terms, "left_foot_position": {"func": "foot_position", "params": {"side": 0}}}, robot)
    with pytest.raises(ValueError, match="terms.clock.scale: no such setting"):
        ObservationManager({**terms, "clock": {"func": "clock", "scale": 2}}, robot)
    with pytest.raises(ValueError, match="noise.motor_torque: no such observation block"):
        ObservationManager(terms, robot, {"motor_torque": 0.1})


def _env(terms=None, seed=3):
    cfg = compose("reference", "none")
    env_cfg = cfg.env if terms is None else {**_plain(cfg.env), "observation": {**_plain(cfg.env.observation),
                                                                               "terms": terms}}
    return make_env(env_cfg, cfg.reward, cfg.randomization, SyntheticProvider(), mjcf=cassie_mjcf(), num_envs=2,
                    seed=seed)


def _plain(node):
    from omegaconf import OmegaConf
    return OmegaConf.to_container(node, resolve=True)


def test_a_declared_layout_is_the_blocks_in_order_with_noise_and_clip():
    """Reordered and reduced: each block is the default layout's block; a clipped block is
    bounded; a noisy block differs with the stated spread, the others not at all."""
    base = _env()
    base_td = base.reset()
    ref = base_td["observation"].numpy()
    terms = {"clock": {"func": "clock"},
             "motor_velocity": {"func": "motor_velocity", "noise": 0.3},
             "pelvis_orientation": {"func": "base_orientation", "clip": 0.5}}
    env = _env(terms)
    env_td = env.reset()
    obs = env_td["observation"].numpy()
    assert obs.shape == (2, 2 + 10 + 4) and env.observation_spec["observation"].shape == (2, 16)
    s, b = env.obs_slices, base.obs_slices
    np.testing.assert_array_equal(obs[:, s["clock"]], ref[:, b["clock"]])
    np.testing.assert_array_equal(obs[:, s["pelvis_orientation"]], np.clip(ref[:, b["pelvis_orientation"]], -0.5, 0.5))
    assert np.abs(ref[:, b["pelvis_orientation"]]).max() > 0.5      # the clip acted
    diffs = []
    for _ in range(10):                 # zero actions: the same motion, only the observations differ
        base_td["action"] = torch.zeros(2, base.num_motors)
        env_td["action"] = torch.zeros(2, env.num_motors)
        base_td, env_td = base.step(base_td)["next"], env.step(env_td)["next"]
        diffs.append(env_td["observation"][:, s["motor_velocity"]].numpy()
                     - base_td["observation"][:, b["motor_velocity"]].numpy())
        np.testing.assert_array_equal(env_td["observation"][:, s["clock"]], base_td["observation"][:, b["clock"]])
    assert np.std(np.concatenate(diffs)) == pytest.approx(0.3, rel=0.2)
