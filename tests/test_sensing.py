"""Sensor noise (``env.observation.noise``) and actuation delay (``env.action_latency``): the
noise has the stated spread on the named blocks and nowhere else; a delay of L physics steps is
L steps of the old set-points, then the new ones, re-done here on a copy of the robot's data."""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import pytest
import torch
from env_fixtures import SyntheticProvider, cassie_mjcf, compose

from srbm.env import make_env


def _env(overrides=(), num_envs=8):
    cfg = compose("reference", "none", list(overrides))
    return make_env(cfg.env, cfg.reward, cfg.randomization, SyntheticProvider(), mjcf=cassie_mjcf(),
                    num_envs=num_envs, seed=2)


def _observations(env, steps=20):
    td = env.reset()        # the noise is drawn after the start states: the same start states
    out = [td["observation"].numpy()]
    for _ in range(steps):
        td["action"] = torch.zeros(env.num_envs, 10)
        td = env.step(td)["next"]
        out.append(td["observation"].numpy())
    return np.concatenate(out)


def test_sensor_noise_has_the_stated_spread_on_its_blocks_only():
    env = _env()
    clean = _observations(env)
    noisy = _observations(_env(["+env.observation.noise={pelvis_angular_velocity: 0.2, motor_velocity: 0.5}"]))
    diff = noisy - clean
    sl = env.obs_slices
    assert np.std(diff[:, sl["pelvis_angular_velocity"]]) == pytest.approx(0.2, rel=0.12)
    assert np.std(diff[:, sl["motor_velocity"]]) == pytest.approx(0.5, rel=0.12)
    others = np.ones(diff.shape[1], bool)
    others[sl["pelvis_angular_velocity"]] = others[sl["motor_velocity"]] = False
    assert np.abs(diff[:, others]).max() < 1e-5
    with pytest.raises(ValueError, match="no such observation block"):
        _env(["+env.observation.noise={gyro: 0.1}"])


@pytest.mark.parametrize("latency", [0.0, 0.005])
def test_an_actuation_delay_holds_the_old_set_points_that_long(latency):
    env = _env([f"env.action_latency={latency}"], num_envs=1)
    assert env.sim.latency_substeps == round(latency / env.dt_sim)
    td = env.reset()
    m, d = env.sim.models[0], env.sim.datas[0]
    twin = copy.deepcopy(d)
    action = torch.linspace(-0.8, 0.8, 10).reshape(1, 10)
    td["action"] = action
    targets = env._action_centre(env, env.episode_time + env.policy_dt) + env.action_scale * action.double().numpy()
    env.step(td)
    late = env.sim.latency_substeps
    if late:
        mujoco.mj_step(m, twin, nstep=late)
    twin.ctrl[env.layout.motor_actuator] = env.sim.ctrl_for(targets)[0]
    mujoco.mj_step(m, twin, nstep=env.sim.substeps[0] - late)
    np.testing.assert_array_equal(d.qpos, twin.qpos)
    with pytest.raises(ValueError, match="action_latency"):
        _env(["env.action_latency=0.0013"], num_envs=1)
