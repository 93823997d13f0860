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


# ---------------------------------------------------------------------- the reference path (srbm.env.path)
def _paper_path_terms():
    from omegaconf import OmegaConf
    from srbm.config import compose

    return OmegaConf.to_container(compose(["env/observation=paper_path"]).env.observation.terms, resolve=True)


def test_paper_path_is_the_paper_layout_then_the_path_blocks():
    layout = ObservationManager(_paper_path_terms(), default_robot_model()).layout
    assert [list(item) for item in layout] == PUBLISHED + [["path_lateral_offset", 1], ["path_heading_error", 2]]


def test_reference_path_of_a_turned_run_in_closed_form():
    """A run at 2 m/s with a 3 cm sway, turned by 30 degrees and moved to (1, 2): the path runs
    through the loop's mean CoM (1, 2) + R(30) (v T / 2, 0) at 30 degrees."""
    from types import SimpleNamespace

    from srbm.env.path import reference_path

    h, v, period = np.radians(30.0), 2.0, 0.6
    t = np.linspace(0.0, period, 201)
    local = np.stack([v * t, 0.03 * np.sin(2 * np.pi * t / period)], axis=1)
    rot = np.array([[np.cos(h), -np.sin(h)], [np.sin(h), np.cos(h)]])
    p = np.concatenate([[1.0, 2.0] + local @ rot.T, np.full((t.size, 1), 0.9)], axis=1)
    ref = SimpleNamespace(traj=SimpleNamespace(t=t, p=p, q=np.tile([1.0, 0, 0, 0], (t.size, 1))),
                          displacement=p[-1] - p[0])
    np.testing.assert_allclose(reference_path(ref), [*([1.0, 2.0] + rot @ [v * period / 2, 0.0]), h], atol=1e-9)
    still = SimpleNamespace(traj=SimpleNamespace(t=t, p=np.zeros((t.size, 3)), q=np.tile(
        [np.cos(h / 2), 0, 0, np.sin(h / 2)], (t.size, 1))), displacement=np.zeros(3))
    assert reference_path(still)[2] == pytest.approx(h)      # one that does not travel: its start yaw


def test_path_terms_in_closed_form():
    """On a path through (1, 2) at 30 degrees: a CoM 0.5 m along it and 0.3 m to its left is 0.3 m
    off; a pelvis at 50 degrees is 20 degrees off (and at -170 degrees on a 170-degree path, too)."""
    from types import SimpleNamespace

    from srbm import rotations as quat
    from srbm.env.observations import OBSERVATIONS

    h = np.radians(30.0)
    along, left = np.array([np.cos(h), np.sin(h)]), np.array([-np.sin(h), np.cos(h)])
    com = np.array([[*([1.0, 2.0] + 0.5 * along + 0.3 * left), 0.9], [*([1.0, 2.0] - 0.2 * left), 0.9]])
    state = SimpleNamespace(com=com, path=np.array([[1.0, 2.0, h], [1.0, 2.0, h]]),
                            pelvis_quat=quat.from_yaw(np.radians([50.0, 10.0])))
    np.testing.assert_allclose(OBSERVATIONS.get("path_lateral_offset")(None, state)[:, 0], [0.3, -0.2], atol=1e-12)
    error = np.radians([20.0, -20.0])
    np.testing.assert_allclose(OBSERVATIONS.get("path_heading_error")(None, state),
                               np.stack([np.sin(error), np.cos(error)], 1), atol=1e-12)
    state.path[:, 2], state.pelvis_quat = np.radians(170.0), quat.from_yaw(np.radians([-170.0, 170.0]))
    np.testing.assert_allclose(OBSERVATIONS.get("path_heading_error")(None, state)[:, 0],
                               np.sin(np.radians([20.0, 0.0])), atol=1e-12)


def test_path_terms_see_a_robot_placed_off_its_path():
    """In the env: the robot turned by 0.4 rad about its CoM and moved 0.25 m to the left of its
    path (the x axis of the synthetic run) is observed 0.25 m + its start offset off, and 0.4 rad +
    its start yaw off its heading; the lateral_drift reward sees the same offset."""
    from srbm import rotations as quat
    from srbm.env.path import reference_path
    from srbm.env.rewards import REWARD_TERMS

    env = _env(_paper_path_terms(), seed=1)
    env.reset()
    state = env.last_state
    np.testing.assert_allclose(state.path[0], reference_path(env.references()[0]))
    np.testing.assert_allclose(state.path[0, 1:], 0.0, atol=1e-12)            # the synthetic run's x axis
    lay, psi, shift = env.layout, 0.4, 0.25
    qpos, qvel = state.qpos[0].copy(), np.zeros_like(state.qvel[0])
    com, base, q = state.com[0], qpos[lay.pelvis_qpos_pos], qpos[lay.pelvis_qpos_quat]
    qpos[lay.pelvis_qpos_pos] = com + quat.yaw_matrix(psi) @ (base - com) + [0.0, shift, 0.0]
    qpos[lay.pelvis_qpos_quat] = quat.mul(quat.from_yaw(psi), q)
    env.sim.reset(0, qpos, qvel, env.sim.nominal_motor)
    placed = env._state(env._prev_action, env._prev_action)
    obs = env._observe(placed)
    s = env.obs_slices
    np.testing.assert_allclose(placed.com[0], com + [0.0, shift, 0.0], atol=1e-9)   # a rigid turn and shift
    assert obs[0, s["path_lateral_offset"]][0] == pytest.approx(com[1] + shift, abs=1e-6)
    error = quat.yaw(q) + psi
    np.testing.assert_allclose(obs[0, s["path_heading_error"]], [np.sin(error), np.cos(error)], atol=1e-6)
    assert REWARD_TERMS.get("lateral_drift")(placed, deadband=0.0, scale=1.0)[0] == pytest.approx(
        np.exp(-abs(com[1] + shift)), abs=1e-9)
